// The persistent voxel set a continuous pipeline accumulates (and a multi-view answer builds
// afresh): coordinate and feature rows in arrival order with their hash table, the device
// counters of the insertion (points in, rows, new rows, points seen before, dropped), and the
// recorded insertion (ops/voxel_hash.h record_voxelize) and reset. Planned at start-up.
#pragma once

#include <cstdint>

#include "embodied/core/status.h"
#include "embodied/nets/sparse_layers.h"
#include "embodied/nets/sparse_tensor.h"
#include "embodied/ops/voxel_hash.h"
#include "embodied/vk/graph.h"

namespace ep::perception {

class VoxelSet {
 public:
  // `capacity` rows; `inserts` points at most per insertion (sizes the table and the scratch).
  void plan(vk::GraphBuilder& g, nets::CountSlots& slots, uint32_t capacity, uint32_t inserts);

  // Inserts counts[points_index()] vec4 points of `points` (p's size, origin and clamp; its
  // capacities are the set's).
  Status record_insert(vk::GraphBuilder& g, ops::VoxelizeParams p, vk::View points, vk::View counts) const;
  // Start-up: the empty table.
  void record_clear_table(vk::GraphBuilder& g) const { ops::record_voxel_table_clear(g, set_.table); }
  // An empty set: no rows, no points seen.
  void record_reset(vk::GraphBuilder& g, vk::View counts) const;

  // The rows as a stride-1 sparse tensor (3 channels: the representative's xyz).
  const nets::SparseTensor& rows() const { return set_; }
  const ops::VoxelCounters& counters() const { return counters_; }
  uint32_t points_index() const { return counters_.in_count; }
  uint32_t inserts() const { return inserts_; }

 private:
  nets::SparseTensor set_;
  ops::VoxelCounters counters_;
  nets::SetScratch scratch_;
  uint32_t inserts_ = 0;
};

}  // namespace ep::perception
