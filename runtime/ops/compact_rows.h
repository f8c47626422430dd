// Stream compaction of sparse rows (MinkowskiPruning): the rows with keep = 1, in their order,
// to a new set; optionally each kept row's source index. Counts on the device.
#pragma once

#include <cstdint>

#include "embodied/core/status.h"
#include "embodied/vk/graph.h"

namespace ep::ops {

struct CompactParams {
  uint32_t channels = 0;  // 0: coordinates only
  uint32_t in_capacity = 0, out_capacity = 0;
  uint32_t in_count = 0, out_count = 0, kept_total = 0;  // counts[] slots
};

// `prefix` and `scan_blocks` are scratch (in_capacity words; prefix_scan_scratch_bytes).
Status record_compact_rows(vk::GraphBuilder& g, const CompactParams& p, vk::View keep, vk::View prefix,
                           vk::View scan_blocks, vk::View coords_in, vk::View feats_in, vk::View coords_out,
                           vk::View feats_out, vk::View source, vk::View counts);

}  // namespace ep::ops
