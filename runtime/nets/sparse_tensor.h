// A sparse tensor on the device: coordinate rows (ivec4, multiples of `stride` input voxels),
// feature rows ([rows][C4] vec4), its hash table (for lookups by later kernel maps) and the
// counts[] slot holding its row count this frame. Capacity is fixed at start-up.
#pragma once

#include <cstdint>

#include "embodied/ops/voxel_hash.h"
#include "embodied/vk/graph.h"

namespace ep::nets {

struct SparseTensor {
  vk::View coords;
  vk::View feats;
  uint32_t channels = 0;
  uint32_t capacity = 0;
  uint32_t count_index = 0;
  int32_t stride = 1;
  ops::VoxelTable table;
};

// Hands out counts[] slots; the counts tensor is sized from the total once recording is done.
class CountSlots {
 public:
  uint32_t take() { return next_++; }
  uint32_t take(uint32_t n) {
    const uint32_t first = next_;
    next_ += n;
    return first;
  }
  uint32_t size() const { return next_; }

 private:
  uint32_t next_ = 0;
};

// A sparse tensor: coordinates, features, a count slot, and a hash table for later lookups when
// `with_table`; per frame (activations) or kept from frame to frame (kState).
SparseTensor make_sparse_tensor(vk::GraphBuilder& g, const char* name, uint32_t channels, uint32_t capacity,
                                int32_t stride, CountSlots& counts, bool with_table = true,
                                vk::MemoryCategory category = vk::MemoryCategory::kActivations);

// Allocates a table of `slots` entries as persistent state or per-frame activations.
ops::VoxelTable make_voxel_table(vk::GraphBuilder& g, const char* name, uint32_t slots, vk::MemoryCategory category);

}  // namespace ep::nets
