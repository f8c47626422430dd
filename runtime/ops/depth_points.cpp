#include "embodied/ops/depth_points.h"

#include <algorithm>
#include <cmath>
#include <cstddef>

#include "embodied/ops/dispatch_grid.h"
#include "embodied/ops/prefix_scan.h"

// Built with -ffp-contract=off (runtime/CMakeLists.txt): the reference's float64 sums must not
// become fused multiply-adds on targets that have them.

namespace ep::ops {
namespace {

constexpr uint32_t kLocal = 64;
constexpr uint32_t kMaxRaw = 65535;

struct Push {
  uint32_t pixel_capacity, point_capacity;
  uint32_t chunks_slot, valid_slot, points_slot;
};

static_assert(offsetof(DepthPointsParamBlock, k32) == 32);
static_assert(offsetof(DepthPointsParamBlock, shift32) == 48);
static_assert(offsetof(DepthPointsParamBlock, m32) == 64);
static_assert(offsetof(DepthPointsParamBlock, k64) == 112);
static_assert(offsetof(DepthPointsParamBlock, m64) == 144);
static_assert(offsetof(DepthPointsParamBlock, shift64) == 240);
static_assert(sizeof(DepthPointsParamBlock) == 256);

bool use_f64(const vk::Context& ctx, const DepthPointsConfig& c) {
  return c.variant != DepthPointsVariant::kFloat32 && ctx.features().float64;
}

const char* shader_name(const vk::Context& ctx, const DepthPointsConfig& c) {
  const bool i64 = c.int64_index && ctx.features().int64;
  if (use_f64(ctx, c)) return i64 ? "depth_points" : "depth_points_i32";
  return i64 ? "depth_points_f32" : "depth_points_f32_i32";
}

// Smallest raw in [1, 65535] with keep(raw), for a predicate false then true (65536: none).
template <typename Pred>
uint32_t first_true(Pred keep) {
  uint32_t lo = 1, hi = kMaxRaw + 1;
  while (lo < hi) {
    const uint32_t mid = lo + (hi - lo) / 2;
    if (keep(mid)) hi = mid;
    else lo = mid + 1;
  }
  return lo;
}

double metres(uint32_t raw, double shift) { return double(raw) / shift; }

}  // namespace

uint64_t depth_points_depth_bytes(const DepthPointsConfig& c) {
  return uint64_t(DepthPointsScratch::chunks(c)) * DepthPointsScratch::kChunk * 2;  // whole chunks
}
uint64_t depth_points_output_bytes(const DepthPointsConfig& c) { return uint64_t(c.point_capacity) * 16; }
uint64_t depth_points_param_bytes() { return sizeof(DepthPointsParamBlock); }
uint64_t DepthPointsScratch::scan_block_bytes(const DepthPointsConfig& c) {
  return prefix_scan_scratch_bytes(chunks(c));
}

Status encode_depth_frame(const DepthPointsConfig& c, const DepthFrame& f, DepthPointsParamBlock* out) {
  if (f.width == 0 || f.height == 0 || f.width > c.max_width || f.height > c.max_height) {
    return Status::error(StatusCode::kInvalidArgument, "depth points: a %ux%u frame, capacity %ux%u", f.width,
                         f.height, c.max_width, c.max_height);
  }
  if (f.budget > c.point_capacity) {
    return Status::error(StatusCode::kCapacityExceeded, "depth points: budget %u over the point capacity %u", f.budget,
                         c.point_capacity);
  }
  if (!std::isfinite(f.fx) || !std::isfinite(f.fy) || f.fx == 0 || f.fy == 0 || !std::isfinite(f.cx) ||
      !std::isfinite(f.cy)) {
    return Status(StatusCode::kInvalidArgument, "depth points: intrinsics must be finite with fx, fy != 0");
  }
  for (double m : f.world_from_camera) {
    if (!std::isfinite(m)) return Status(StatusCode::kInvalidArgument, "depth points: non-finite world_from_camera");
  }
  if (!(f.depth_shift > 0) || !std::isfinite(f.depth_shift)) {
    return Status(StatusCode::kInvalidArgument, "depth points: depth_shift must be finite and positive");
  }
  if (f.invalid_raw > kMaxRaw) return Status(StatusCode::kInvalidArgument, "depth points: invalid_raw over 65535");
  uint32_t raw_lo = 1, raw_hi = kMaxRaw;
  if (f.range_limits) {
    if (std::isnan(f.min_depth_m) || std::isnan(f.max_depth_m) || f.min_depth_m > f.max_depth_m) {
      return Status(StatusCode::kInvalidArgument, "depth points: range limits need min <= max");
    }
    // raw / shift is monotonic in raw, so the kept raws are one interval, found exactly.
    const double s = f.depth_shift, lo_m = f.min_depth_m, hi_m = f.max_depth_m;
    raw_lo = first_true([&](uint32_t r) { return metres(r, s) >= lo_m; });
    raw_hi = first_true([&](uint32_t r) { return metres(r, s) > hi_m; }) - 1;
  }
  DepthPointsParamBlock b{};
  b.width = f.width;
  b.height = f.height;
  b.raw_lo = raw_lo;
  b.raw_hi = raw_hi;
  b.invalid_raw = f.invalid_raw;
  b.budget = f.budget;
  const double k[4] = {f.fx, f.fy, f.cx, f.cy};
  for (int i = 0; i < 4; ++i) b.k64[i] = k[i], b.k32[i] = float(k[i]);
  for (int i = 0; i < 12; ++i) b.m64[i] = f.world_from_camera[i], b.m32[i] = float(f.world_from_camera[i]);
  b.shift64[0] = f.depth_shift;
  b.shift32[0] = float(f.depth_shift);
  *out = b;
  return Status::ok();
}

std::array<double, 16> world_from_camera(const std::array<double, 16>& a, const std::array<double, 16>& t) {
  std::array<double, 16> m{};
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) {
      double s = a[i * 4 + 0] * t[0 * 4 + j];
      s = s + a[i * 4 + 1] * t[1 * 4 + j];
      s = s + a[i * 4 + 2] * t[2 * 4 + j];
      s = s + a[i * 4 + 3] * t[3 * 4 + j];
      m[i * 4 + j] = s;
    }
  }
  return m;
}

bool depth_points_bit_exact(const vk::Context& ctx, const DepthPointsConfig& c) { return use_f64(ctx, c); }

Status record_depth_points(vk::GraphBuilder& g, const DepthPointsConfig& c, vk::View depth, vk::View params,
                           const DepthPointsScratch& s, vk::View points, vk::View counts,
                           const DepthPointsCounters& k) {
  if (c.max_width == 0 || c.max_height == 0 || c.point_capacity == 0) {
    return Status(StatusCode::kInvalidArgument, "depth points: capacities must be positive");
  }
  if (uint64_t(c.max_width) * c.max_height > (1ull << 31) || c.point_capacity > (1u << 31)) {
    return Status(StatusCode::kInvalidArgument, "depth points: more than 2^31 pixels or points");
  }
  if (c.variant == DepthPointsVariant::kExactF64 && !g.context().features().float64) {
    return Status(StatusCode::kUnsupported, "depth points: the exact variant needs float64 (shaderFloat64)");
  }
  if (k.chunks == k.valid || k.chunks == k.points || k.valid == k.points) {
    return Status(StatusCode::kInvalidArgument, "depth points: the three counters need distinct slots");
  }
  const uint32_t chunks = DepthPointsScratch::chunks(c);
  const Push push{c.pixel_capacity(), c.point_capacity, k.chunks, k.valid, k.points};
  const uint64_t counts_bytes = uint64_t(std::max({k.chunks, k.valid, k.points}) + 1) * 4;
  const uint64_t chunk_bytes = DepthPointsScratch::chunk_bytes(c);
  const char* shader = shader_name(g.context(), c);

  // MODE 0: valid pixels per chunk, and this frame's chunk count.
  const vk::Arg count_args[] = {
      vk::in(depth, depth_points_depth_bytes(c)),   vk::in(params, depth_points_param_bytes()),
      vk::out(s.chunk_counts, chunk_bytes),         vk::in(s.prefix, chunk_bytes),   // prefix, points:
      vk::in(points, depth_points_output_bytes(c)),  vk::inout(counts, counts_bytes),  // bound, unused
  };
  EP_RETURN_IF_ERROR(g.dispatch(shader, {0}, count_args, &push, sizeof(push), grid_1d(chunks, kLocal)));
  // Rank of each chunk's first valid pixel; the total is n.
  EP_RETURN_IF_ERROR(record_prefix_scan(g, chunks, s.chunk_counts, s.prefix, s.scan_blocks, counts, k.chunks, k.valid));
  // MODE 1: one invocation per output row: its sampled pixel becomes a point; the point count.
  // (chunk_counts: bound, unused.)
  const vk::Arg emit_args[] = {
      vk::in(depth, depth_points_depth_bytes(c)),   vk::in(params, depth_points_param_bytes()),
      vk::in(s.chunk_counts, chunk_bytes),          vk::in(s.prefix, chunk_bytes),
      vk::out(points, depth_points_output_bytes(c)), vk::inout(counts, counts_bytes),
  };
  return g.dispatch(shader, {1}, emit_args, &push, sizeof(push), grid_1d(c.point_capacity, kLocal));
}

void stride_sample_reference(uint32_t n, uint32_t budget, std::vector<uint32_t>* indices) {
  indices->clear();
  if (n <= budget) {
    for (uint32_t i = 0; i < n; ++i) indices->push_back(i);
    return;
  }
  for (uint32_t i = 0; i < budget; ++i) indices->push_back(uint32_t((uint64_t(i) * n) / budget));
}

uint32_t depth_points_reference(const DepthFrame& f, const uint16_t* depth, std::vector<float>* points_xyz4) {
  struct Pixel {
    uint32_t u, v, raw;
  };
  std::vector<Pixel> valid;
  for (uint32_t v = 0; v < f.height; ++v) {
    for (uint32_t u = 0; u < f.width; ++u) {
      uint32_t raw = depth[size_t(v) * f.width + u];
      if (f.invalid_raw != 0 && raw == f.invalid_raw) raw = 0;
      if (raw == 0) continue;
      const double d = double(raw) / f.depth_shift;
      if (f.range_limits && !(d >= f.min_depth_m && d <= f.max_depth_m)) continue;
      valid.push_back({u, v, raw});
    }
  }
  std::vector<uint32_t> pick;
  stride_sample_reference(uint32_t(valid.size()), f.budget, &pick);
  const auto& m = f.world_from_camera;
  points_xyz4->assign(pick.size() * 4, 0.f);
  for (size_t i = 0; i < pick.size(); ++i) {
    const Pixel& p = valid[pick[i]];
    const double d = double(p.raw) / f.depth_shift;
    const double x = ((double(p.u) - f.cx) * d) / f.fx;
    const double y = ((double(p.v) - f.cy) * d) / f.fy;
    const double z = d;
    for (int r = 0; r < 3; ++r) {
      double s = m[r * 4 + 0] * x;
      s = s + m[r * 4 + 1] * y;
      s = s + m[r * 4 + 2] * z;
      s = s + m[r * 4 + 3];
      (*points_xyz4)[i * 4 + r] = float(s);
    }
  }
  return uint32_t(valid.size());
}

}  // namespace ep::ops
