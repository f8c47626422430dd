#include "embodied/perception/voxel_set.h"

#include <algorithm>

#include "embodied/ops/prefix_scan.h"

namespace ep::perception {

void VoxelSet::plan(vk::GraphBuilder& g, nets::CountSlots& slots, uint32_t capacity, uint32_t inserts) {
  inserts_ = inserts;
  counters_.in_count = slots.take();
  counters_.new_total = slots.take();
  counters_.point_base = slots.take();
  counters_.overflow = slots.take();
  set_.channels = 3;
  set_.capacity = capacity;
  set_.stride = 1;
  set_.count_index = slots.take();
  counters_.rows = set_.count_index;
  set_.coords = g.tensor("voxel coords", uint64_t(capacity) * 16, vk::MemoryCategory::kState);
  set_.feats = g.tensor("voxel feats", uint64_t(capacity) * 16, vk::MemoryCategory::kState);
  set_.table = nets::make_voxel_table(g, "voxels", ops::voxel_table_slots(capacity, inserts), vk::MemoryCategory::kState);
  scratch_ = nets::make_set_scratch(g, std::max(inserts, capacity));
}

Status VoxelSet::record_insert(vk::GraphBuilder& g, ops::VoxelizeParams p, vk::View points, vk::View counts) const {
  p.point_capacity = inserts_;
  p.row_capacity = set_.capacity;
  return ops::record_voxelize(g, p, points, set_.table, scratch_.voxel, set_.coords, set_.feats, counts, counters_);
}

void VoxelSet::record_reset(vk::GraphBuilder& g, vk::View counts) const {
  ops::record_voxel_table_clear(g, set_.table);
  g.fill(counts.tensor, counts.offset + uint64_t(set_.count_index) * 4, 4, 0);
  g.fill(counts.tensor, counts.offset + uint64_t(counters_.point_base) * 4, 4, 0);
}

void VoxelSet::plan_eviction(vk::GraphBuilder& g, nets::CountSlots& slots) {
  evict_.rows = set_.count_index;
  evict_.evicted = slots.take();
  evict_.evicted_total = slots.take();
  evict_.overflow = counters_.overflow;
  evict_.scratch = slots.take(ops::kVoxelEvictScratchCounters);
  const uint32_t cap = set_.capacity;
  evict_scratch_.keep = g.tensor("evict keep", uint64_t(cap) * 4, vk::MemoryCategory::kActivations);
  evict_scratch_.prefix = g.tensor("evict prefix", uint64_t(cap) * 4, vk::MemoryCategory::kActivations);
  evict_scratch_.scan_blocks = g.tensor("evict scan blocks", ops::prefix_scan_scratch_bytes(cap), vk::MemoryCategory::kActivations);
  evict_scratch_.coords = g.tensor("evict coords", uint64_t(cap) * 16, vk::MemoryCategory::kActivations);
  evict_scratch_.feats = g.tensor("evict feats", uint64_t(cap) * 16, vk::MemoryCategory::kActivations);
  evict_frame_ = g.tensor("evict frame", ops::kVoxelEvictFrameBytes, vk::MemoryCategory::kStaging);
}

Status VoxelSet::record_evict(vk::GraphBuilder& g, vk::View counts) const {
  if (evict_frame_ == vk::kNoTensor) return Status(StatusCode::kInternal, "voxel set: eviction was not planned");
  const uint32_t room = set_.capacity > inserts_ ? set_.capacity - inserts_ : 0;
  return ops::record_voxel_evict(g, {set_.capacity, room}, evict_frame_, set_.table, set_.coords, set_.feats,
                                 evict_scratch_, counts, evict_);
}

Status VoxelSet::record_cull(vk::GraphBuilder& g, vk::View points, vk::View counts) const {
  if (evict_frame_ == vk::kNoTensor) return Status(StatusCode::kInternal, "voxel set: eviction was not planned");
  return ops::record_voxel_cull_points(g, evict_frame_, points, inserts_, counts, counters_.in_count);
}

Status VoxelSet::write_evict_frame(vk::Graph& graph, const std::array<float, 3>& camera, float radius) const {
  const float block[4] = {camera[0], camera[1], camera[2], radius};
  return graph.write(evict_frame_, block, sizeof(block));
}

}  // namespace ep::perception
