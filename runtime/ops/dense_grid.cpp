#include "embodied/ops/dense_grid.h"

#include <algorithm>

#include "embodied/ops/dispatch_grid.h"
#include "embodied/ops/prefix_scan.h"

namespace ep::ops {
namespace {

struct Push {
  uint32_t c4, capacity, rows;
  int32_t cell;
  uint32_t x, y, z;
  uint32_t c4_offset;
};

}  // namespace

Status record_densify(vk::GraphBuilder& g, const DensifyParams& p, vk::View coords, vk::View feats, vk::View volume,
                      vk::View counts) {
  if (!p.channels || p.channels % 4 || p.channel_offset % 4 || !p.capacity || !p.cells() || p.cell <= 0) {
    return Status(StatusCode::kInvalidArgument, "densify: channels and offset must be multiples of 4, sizes positive");
  }
  const uint64_t plane = p.cells() * 16;
  const uint64_t end = (p.channel_offset + p.channels) / 4 * plane;
  g.fill(volume.tensor, volume.offset + p.channel_offset / 4 * plane, p.channels / 4 * plane, 0);
  EP_RETURN_IF_ERROR(g.status());
  const Push push{p.channels / 4, p.capacity, p.rows_count, p.cell, p.x, p.y, p.z, p.channel_offset / 4};
  const vk::Arg a[] = {vk::in(coords, uint64_t(p.capacity) * 16),
                       vk::in(feats, uint64_t(p.capacity) * p.channels * 4),
                       vk::inout(volume, end),
                       vk::in(counts, 4),  // labels: unused in this mode
                       vk::in(counts, uint64_t(p.rows_count + 1) * 4)};
  vk::View args = g.tensor("densify args", 12, vk::MemoryCategory::kActivations);
  EP_RETURN_IF_ERROR(record_indirect_args(g, counts, p.rows_count, 64, p.capacity, args));
  return g.dispatch_indirect("dense_grid", {0u}, a, &push, sizeof(push), args.tensor, args.offset);
}

Status record_channel_argmax(vk::GraphBuilder& g, uint32_t channels, uint64_t cells, vk::View volume, vk::View labels) {
  if (!channels || !cells) return Status(StatusCode::kInvalidArgument, "argmax: empty volume");
  const Push push{channels, 0, 0, 1, static_cast<uint32_t>(cells), 1, 1, 0};
  const uint64_t vbytes = uint64_t((channels + 3) / 4) * cells * 16;
  const vk::Arg a[] = {vk::in(volume, 16), vk::in(volume, 16), vk::in(volume, vbytes), vk::out(labels, cells * 4),
                       vk::in(volume, 16)};
  return g.dispatch("dense_grid", {1u}, a, &push, sizeof(push), grid_1d(cells, 64));
}

void densify_reference(const DensifyParams& p, const std::vector<std::array<int32_t, 3>>& coords, const float* feats,
                       float* vol) {
  const uint64_t cells = p.cells();
  for (uint32_t c = 0; c < p.channels; ++c) std::fill(vol + (p.channel_offset + c) * cells, vol + (p.channel_offset + c + 1) * cells, 0.f);
  for (size_t r = 0; r < coords.size(); ++r) {
    const auto& c = coords[r];
    if (c[0] < 0 || c[1] < 0 || c[2] < 0) continue;
    const uint32_t qx = c[0] / p.cell, qy = c[1] / p.cell, qz = c[2] / p.cell;
    if (qx >= p.x || qy >= p.y || qz >= p.z) continue;
    const uint64_t idx = (uint64_t(qx) * p.y + qy) * p.z + qz;
    for (uint32_t ch = 0; ch < p.channels; ++ch) vol[(p.channel_offset + ch) * cells + idx] = feats[r * p.channels + ch];
  }
}

void channel_argmax_reference(uint32_t channels, uint64_t cells, const float* vol, uint32_t* labels) {
  for (uint64_t i = 0; i < cells; ++i) {
    uint32_t arg = 0;
    for (uint32_t c = 1; c < channels; ++c) {
      if (vol[c * cells + i] > vol[arg * cells + i]) arg = c;
    }
    labels[i] = arg;
  }
}

}  // namespace ep::ops
