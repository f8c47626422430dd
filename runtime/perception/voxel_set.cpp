#include "embodied/perception/voxel_set.h"

#include <algorithm>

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

}  // namespace ep::perception
