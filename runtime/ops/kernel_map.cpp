#include "embodied/ops/kernel_map.h"

#include "embodied/ops/prefix_scan.h"

namespace ep::ops {

Status record_kernel_map(vk::GraphBuilder& g, const KernelMapParams& p, vk::View coords_out, const VoxelTable& input,
                         vk::View nbr, vk::View counts) {
  if (p.kernel < 1 || p.kernel > 3 || p.input_stride < 1 || !p.out_capacity) {
    return Status(StatusCode::kInvalidArgument, "kernel map: kernel 1..3, positive stride and capacity");
  }
  vk::View args = g.tensor("kernel map args", 12, vk::MemoryCategory::kActivations);
  EP_RETURN_IF_ERROR(record_indirect_args(g, counts, p.out_count_index, 64, p.out_capacity, args));
  const uint32_t push[4] = {input.slots - 1, static_cast<uint32_t>(p.input_stride), p.out_count_index, p.out_capacity};
  const vk::Arg a[] = {
      vk::in(coords_out, uint64_t(p.out_capacity) * 16),
      vk::in(input.keys, VoxelTable::key_bytes(input.slots)),
      vk::in(input.rows, VoxelTable::word_bytes(input.slots)),
      vk::out(nbr, uint64_t(p.out_capacity) * p.volume() * 4),
      vk::in(counts, uint64_t(p.out_count_index + 1) * 4),
  };
  return g.dispatch_indirect("kernel_map", {p.kernel}, a, push, sizeof(push), args.tensor, args.offset);
}

void kernel_map_reference(const KernelMapParams& p, const std::vector<Coord>& out_coords,
                          const std::map<Coord, uint32_t>& input, std::vector<uint32_t>* nbr) {
  const uint32_t K = p.volume();
  const int center = p.kernel == 3 ? 1 : 0;
  nbr->assign(out_coords.size() * K, kNoRow);
  for (size_t o = 0; o < out_coords.size(); ++o) {
    for (uint32_t k = 0; k < K; ++k) {
      const int i[3] = {int(k % p.kernel), int((k / p.kernel) % p.kernel), int(k / (p.kernel * p.kernel))};
      Coord c;
      for (int a = 0; a < 3; ++a) c[a] = out_coords[o][a] + (i[a] - center) * p.input_stride;
      auto it = input.find(c);
      if (it != input.end()) (*nbr)[o * K + k] = it->second;
    }
  }
}

}  // namespace ep::ops
