#include "nets/sparse_tensor.h"

#include <string>

namespace ep::nets {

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
