// Deterministic top-k row selection on the device: keep[i] = 1 for the k rows with the highest
// score (ties to the lower row), or for every row when there are at most k (rows counted on
// the device). A radix select over order-preserving integer keys finds the threshold. Used by
// the head's pruning (MinkowskiPruning of the top-k interpolated scores) and nms_pre.
#pragma once

#include <cstdint>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/vk/graph.h"

namespace ep::ops {

struct TopKParams {
  uint32_t k = 0;
  uint32_t capacity = 0;
  uint32_t count_index = 0;  // counts[] slot with the rows
  uint32_t equal_total = 0;  // counts[] slot (scratch for the tie scan)
};

// Scratch: histogram + state (1 KiB + 16 B), equality flags and their prefix (capacity words
// each), scan blocks.
struct TopKScratch {
  vk::View hist_state, equal, equal_prefix, scan_blocks;
  static uint64_t hist_state_bytes() { return 256 * 4 + 16; }
};

Status record_topk_select(vk::GraphBuilder& g, const TopKParams& p, vk::View scores, const TopKScratch& scratch,
                          vk::View keep, vk::View counts);

void topk_select_reference(const std::vector<float>& scores, uint32_t k, std::vector<uint32_t>* keep);

}  // namespace ep::ops
