// The persistent voxel set a continuous pipeline accumulates (and a multi-view answer builds
// afresh): coordinate and feature rows in arrival order with their hash table, the device
// counters of the insertion (points in, rows, new rows, points seen before, dropped), and the
// recorded insertion (ops/voxel_hash.h record_voxelize) and reset. Planned at start-up.
//
// With eviction planned (the rolling map), record_evict() removes before each insertion the
// voxels farther than the frame's radius from its camera, then the oldest ones while the set
// could not take one more full insertion (ops/voxel_evict.h): the capacity is never reached, so
// nothing is dropped for want of room; record_cull() keeps the frame's points beyond the radius
// out of the set.
#pragma once

#include <array>
#include <cstdint>

#include "embodied/core/status.h"
#include "embodied/nets/sparse_layers.h"
#include "embodied/nets/sparse_tensor.h"
#include "embodied/ops/voxel_evict.h"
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

  // The rolling map: plans eviction (its counters and scratch) and its per-frame block.
  void plan_eviction(vk::GraphBuilder& g, nets::CountSlots& slots);
  Status record_evict(vk::GraphBuilder& g, vk::View counts) const;
  // Marks the frame's points farther than the radius, which record_insert() then skips (so a
  // camera that stands still leaves the set as it is).
  Status record_cull(vk::GraphBuilder& g, vk::View points, vk::View counts) const;
  // Writes the frame's block: the camera centre (aligned world) and the radius (<= 0: none).
  Status write_evict_frame(vk::Graph& graph, const std::array<float, 3>& camera, float radius) const;
  uint32_t evicted_total_index() const { return evict_.evicted_total; }
  uint32_t evicted_index() const { return evict_.evicted; }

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
  ops::VoxelEvictCounters evict_;
  ops::VoxelEvictScratch evict_scratch_;
  vk::TensorId evict_frame_ = vk::kNoTensor;
};

}  // namespace ep::perception
