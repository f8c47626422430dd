// Union of two sparse tensors of one stride (MinkowskiEngine's addition over different maps):
// a's rows in their order, then b's rows that a lacks, in their order; features a + b where
// both exist. `a_table` is a's hash table. Rows beyond the union's capacity are dropped and
// counted. Counts live on the device.
#pragma once

#include <cstdint>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/ops/kernel_map.h"
#include "embodied/ops/voxel_hash.h"
#include "embodied/vk/graph.h"

namespace ep::ops {

struct SparseUnionParams {
  uint32_t channels = 0;
  uint32_t a_capacity = 0, b_capacity = 0, u_capacity = 0;
  uint32_t a_count = 0, b_count = 0, u_count = 0;  // counts[] slots
  uint32_t new_total = 0, overflow = 0;            // counts[] slots (scratch, dropped rows)
};

// Per-b-row scratch: destination, new flags, their prefix; plus scan blocks.
struct SparseUnionScratch {
  vk::View dest, flags, prefix, scan_blocks;
};

Status record_sparse_union(vk::GraphBuilder& g, const SparseUnionParams& p, vk::View a_coords, vk::View a_feats,
                           const VoxelTable& a_table, vk::View b_coords, vk::View b_feats,
                           const SparseUnionScratch& scratch, vk::View u_coords, vk::View u_feats, vk::View counts);

void sparse_union_reference(uint32_t channels, const std::vector<Coord>& a_coords, const std::vector<float>& a_feats,
                            const std::vector<Coord>& b_coords, const std::vector<float>& b_feats,
                            std::vector<Coord>* u_coords, std::vector<float>* u_feats);

}  // namespace ep::ops
