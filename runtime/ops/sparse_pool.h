// Sparse max pooling over a kernel map (MinkowskiMaxPooling): out[o] = channel-wise max of the
// input rows the map lists for o (0 when it lists none). Rows counted on the device.
#pragma once

#include <cstdint>
#include <span>

#include "embodied/core/status.h"
#include "embodied/vk/graph.h"

namespace ep::ops {

struct SparseMaxPoolParams {
  uint32_t volume = 8;  // kernel map entries per row
  uint32_t channels = 0;
  uint32_t out_capacity = 0;
  uint32_t out_count_index = 0;
};

Status record_sparse_max_pool(vk::GraphBuilder& g, const SparseMaxPoolParams& p, vk::View input, vk::View nbr,
                              vk::View output, vk::View counts);

void sparse_max_pool_reference(const SparseMaxPoolParams& p, std::span<const uint32_t> nbr, const float* in, float* out);

}  // namespace ep::ops
