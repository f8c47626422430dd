#include "embodied/ops/view_fusion.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "embodied/ops/dispatch_grid.h"
#include "embodied/ops/prefix_scan.h"

namespace ep::ops {
namespace {

struct Push {
  uint32_t c4, map_h, map_w, slots, rows, old_rows, capacity;
  float voxel_size, input_size;
  uint32_t c4_sparse;
};

uint32_t c4of(uint32_t c) { return (c + 3) / 4; }

uint32_t bits(float f) {
  uint32_t u;
  std::memcpy(&u, &f, 4);
  return u;
}

Status dispatch(vk::GraphBuilder& g, const ViewFusionLevel& l, uint32_t mode, uint32_t slots, uint32_t c4_sparse,
                vk::View coords, vk::View window, vk::View sums, vk::View views, vk::View params, vk::View sparse,
                vk::View fused, vk::View counts, vk::View fresh = {}) {
  const Push push{c4of(l.channels), l.map_h, l.map_w, slots, l.rows_count, l.old_rows_count, l.capacity, l.voxel_size,
                  l.input_size, c4_sparse};
  const uint64_t sums_bytes = uint64_t(l.capacity) * c4of(l.channels) * 16;
  const uint64_t pbytes = g.tensor_bytes(params.tensor) - params.offset;
  const bool reads = mode >= 2;  // modes 2 and 3 read the sums and write `fused` (the window binding: the sums)
  const vk::Arg a[] = {
      vk::in(coords, uint64_t(l.capacity) * 16),
      vk::in(window, reads ? sums_bytes : view_window_bytes(l, slots)),
      reads ? vk::in(sums, sums_bytes) : vk::inout(sums, sums_bytes),
      reads ? vk::in(views, uint64_t(l.capacity) * 4) : vk::inout(views, uint64_t(l.capacity) * 4),
      vk::in(params, pbytes),
      vk::in(sparse, mode == 2 ? uint64_t(l.capacity) * c4_sparse * 16 : sums_bytes),
      reads ? vk::out(fused, uint64_t(l.capacity) * (c4_sparse + c4of(l.channels)) * 16) : vk::in(sums, sums_bytes),
      vk::in(counts, uint64_t(std::max(l.rows_count, l.old_rows_count) + 1) * 4),
      fresh.valid() ? vk::in(fresh, uint64_t(l.capacity) * 4) : vk::in(counts, uint64_t(l.rows_count + 1) * 4),
  };
  vk::View args = g.tensor("view fusion args", 12, vk::MemoryCategory::kActivations);
  EP_RETURN_IF_ERROR(record_indirect_args(g, counts, l.rows_count, 64, l.capacity, args));
  const char* shader = g.context().features().float64 ? "view_fusion" : "view_fusion_f32";
  return g.dispatch_indirect(shader, {mode, l.centres ? 1u : 0u, fresh.valid() ? 1u : 0u}, a, &push, sizeof(push),
                             args.tensor, args.offset);
}

}  // namespace

void write_view_params_header(std::span<uint32_t> params, uint32_t new_slot, uint32_t evict_slot,
                              uint32_t evicted_entry) {
  params[0] = new_slot;
  params[1] = evict_slot;
  params[2] = evicted_entry;
  params[3] = 0;
}

void write_view_params_slot(std::span<uint32_t> params, uint32_t slot, const ViewSlotParams& v) {
  uint32_t* s = params.data() + kViewParamsHeader + slot * kViewParamsSlotWords;
  s[0] = v.active ? 1u : 0u;
  for (int i = 0; i < 16; ++i) s[1 + i] = bits(v.projection[i]);
  s[17] = bits(v.scale_x);
  s[18] = bits(v.scale_y);
  s[19] = 0;
}

Status record_view_fusion(vk::GraphBuilder& g, const ViewFusionLevel& l, uint32_t slots, vk::View coords,
                          vk::View window, vk::View sums, vk::View views, vk::View params, vk::View counts,
                          vk::View fresh) {
  if (!l.channels || !l.map_h || !l.map_w || !l.capacity || !slots) {
    return Status(StatusCode::kInvalidArgument, "view fusion: empty shape");
  }
  return dispatch(g, l, 1, slots, 0, coords, window, sums, views, params, sums, sums, counts, fresh);
}

Status record_view_fusion_concat(vk::GraphBuilder& g, const ViewFusionLevel& l, uint32_t sparse_channels,
                                 vk::View sparse, vk::View sums, vk::View views, vk::View fused, vk::View counts) {
  if (!sparse_channels || sparse_channels % 4) {
    return Status(StatusCode::kInvalidArgument, "view fusion: sparse channels must be a multiple of 4");
  }
  return dispatch(g, l, 2, 1, sparse_channels / 4, sparse, sums, sums, views, sums, sparse, fused, counts);
}

Status record_view_fusion_volume(vk::GraphBuilder& g, const ViewFusionLevel& l, vk::View sums, vk::View views,
                                 vk::View volume, vk::View counts) {
  if (!l.channels || !l.capacity) return Status(StatusCode::kInvalidArgument, "view fusion: empty shape");
  return dispatch(g, l, 3, 1, 0, sums, sums, sums, views, sums, sums, volume, counts);
}

Status record_window_store(vk::GraphBuilder& g, const ViewFusionLevel& l, uint32_t slots, vk::View latest,
                           vk::View window, vk::View params) {
  const uint64_t bytes = l.map_bytes();
  if (!bytes || !slots) return Status(StatusCode::kInvalidArgument, "window store: empty window");
  const uint32_t push[2] = {slots, static_cast<uint32_t>(bytes / 16)};
  const vk::Arg a[] = {vk::in(latest, bytes), vk::out(window, view_window_bytes(l, slots)), vk::in(params, 4)};
  return g.dispatch("window_store", {}, a, push, sizeof(push), grid_1d(bytes / 16, 64));
}

namespace {

void fusion_reference(const ViewFusionLevel& l, size_t rows, const std::array<float, 3>* points, const Coord* coords,
                      std::span<const ViewReference> views, std::vector<float>* feats, std::vector<uint32_t>* counts) {
  const uint32_t plane = l.map_h * l.map_w;
  feats->assign(rows * l.channels, 0.f);
  counts->assign(rows, 0);
  for (size_t r = 0; r < rows; ++r) {
    std::vector<float> sum(l.channels, 0.f);
    for (const ViewReference& v : views) {
      float pt[3];
      for (int a = 0; a < 3; ++a) pt[a] = points ? points[r][a] : float(coords[r][a]) * l.voxel_size;
      float proj[3];
      for (int i = 0; i < 3; ++i) {
        const float* m = &v.params.projection[i * 4];
        float s = m[0] * pt[0] + m[1] * pt[1];
        s = s + m[2] * pt[2];
        s = s + m[3];
        proj[i] = s;
      }
      const float w = std::max(proj[2], 1e-3f);
      const float u = proj[0] / w * v.params.scale_x, vv = proj[1] / w * v.params.scale_y;
      const bool valid = u > 0 && u < l.input_size && vv > 0 && vv < l.input_size && proj[2] > 0;
      const float gx = u / l.input_size * 2.f - 1.f, gy = vv / l.input_size * 2.f - 1.f;
      const float ix = std::nearbyint(((gx + 1.f) / 2.f) * float(l.map_w - 1));
      const float iy = std::nearbyint(((gy + 1.f) / 2.f) * float(l.map_h - 1));
      if (valid) (*counts)[r] += 1;
      if (ix < 0 || iy < 0 || ix >= float(l.map_w) || iy >= float(l.map_h)) continue;
      const uint32_t pix = uint32_t(iy) * l.map_w + uint32_t(ix);
      for (uint32_t c = 0; c < l.channels; ++c) sum[c] += v.map_c4[(size_t(c / 4) * plane + pix) * 4 + c % 4];
    }
    const uint32_t n = (*counts)[r];
    for (uint32_t c = 0; c < l.channels; ++c) (*feats)[r * l.channels + c] = n ? sum[c] / float(n) : 0.f;
  }
}

}  // namespace

void view_fusion_reference(const ViewFusionLevel& l, const std::vector<Coord>& coords, std::span<const ViewReference> views,
                           std::vector<float>* feats, std::vector<uint32_t>* counts) {
  fusion_reference(l, coords.size(), nullptr, coords.data(), views, feats, counts);
}

void view_fusion_reference_points(const ViewFusionLevel& l, const std::vector<std::array<float, 3>>& points,
                                  std::span<const ViewReference> views, std::vector<float>* feats,
                                  std::vector<uint32_t>* counts) {
  fusion_reference(l, points.size(), points.data(), nullptr, views, feats, counts);
}

}  // namespace ep::ops
