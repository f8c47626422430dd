#include "embodied/nets/sparse_tensor.h"

#include <string>

#include "embodied/ops/sparse_conv.h"

namespace ep::nets {

SparseTensor make_sparse_tensor(vk::GraphBuilder& g, const char* name, uint32_t channels, uint32_t capacity,
                                int32_t stride, CountSlots& counts, bool with_table, vk::MemoryCategory category) {
  SparseTensor t;
  t.channels = channels;
  t.capacity = capacity;
  t.stride = stride;
  t.count_index = counts.take();
  const std::string n(name);
  t.coords = g.tensor(n + " coords", uint64_t(capacity) * 16, category);
  t.feats = g.tensor(n + " feats", ops::sparse_feature_bytes(capacity, channels), category);
  if (with_table) t.table = make_voxel_table(g, name, ops::voxel_table_slots(capacity, capacity), category);
  return t;
}

ops::VoxelTable make_voxel_table(vk::GraphBuilder& g, const char* name, uint32_t slots, vk::MemoryCategory category) {
  ops::VoxelTable t;
  t.slots = slots;
  const std::string n(name);
  t.keys = g.tensor(n + " keys", ops::VoxelTable::key_bytes(slots), category);
  t.vals = g.tensor(n + " vals", ops::VoxelTable::word_bytes(slots), category);
  t.rows = g.tensor(n + " rows", ops::VoxelTable::word_bytes(slots), category);
  return t;
}

}  // namespace ep::nets
