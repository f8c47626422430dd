#include "embodied/ops/sparse_pool.h"

#include <algorithm>

#include "embodied/ops/kernel_map.h"
#include "embodied/ops/prefix_scan.h"

namespace ep::ops {

Status record_sparse_max_pool(vk::GraphBuilder& g, const SparseMaxPoolParams& p, vk::View input, vk::View nbr,
                              vk::View output, vk::View counts) {
  if (!p.volume || !p.channels || !p.out_capacity) return Status(StatusCode::kInvalidArgument, "sparse max pool: empty shape");
  const uint32_t c4 = (p.channels + 3) / 4;
  vk::View args = g.tensor("max pool args", 12, vk::MemoryCategory::kActivations);
  EP_RETURN_IF_ERROR(record_indirect_args(g, counts, p.out_count_index, 64, p.out_capacity, args));
  const uint32_t push[3] = {c4, p.out_count_index, p.out_capacity};
  const vk::Arg a[] = {vk::in(input, g.tensor_bytes(input.tensor) - input.offset),
                       vk::in(nbr, uint64_t(p.out_capacity) * p.volume * 4),
                       vk::out(output, uint64_t(p.out_capacity) * c4 * 16),
                       vk::in(counts, uint64_t(p.out_count_index + 1) * 4)};
  return g.dispatch_indirect("sparse_max_pool", {p.volume}, a, push, sizeof(push), args.tensor, args.offset);
}

void sparse_max_pool_reference(const SparseMaxPoolParams& p, std::span<const uint32_t> nbr, const float* in, float* out) {
  const size_t rows = nbr.size() / p.volume;
  for (size_t o = 0; o < rows; ++o) {
    for (uint32_t c = 0; c < p.channels; ++c) {
      float m = 0.f;
      bool any = false;
      for (uint32_t k = 0; k < p.volume; ++k) {
        const uint32_t s = nbr[o * p.volume + k];
        if (s == kNoRow) continue;
        const float v = in[size_t(s) * p.channels + c];
        m = any ? std::max(m, v) : v;
        any = true;
      }
      out[o * p.channels + c] = m;
    }
  }
}

}  // namespace ep::ops
