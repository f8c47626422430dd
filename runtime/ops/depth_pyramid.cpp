#include "embodied/ops/depth_pyramid.h"

#include <algorithm>
#include <cmath>

#include "embodied/ops/dispatch_grid.h"

namespace ep::ops {
namespace {

constexpr uint32_t kLocal = 64;

struct Push {
  uint32_t level;
  uint32_t pixel_capacity;  // of the level written
};

uint32_t level_size(uint32_t n, uint32_t level) { return n >> level; }

uint64_t level_pixels(const DepthPyramidConfig& c, uint32_t level) {
  return uint64_t(level_size(c.max_width, level)) * level_size(c.max_height, level);
}

}  // namespace

LevelCamera level_camera(const DepthCameraBlock& b, uint32_t level) {
  const float s = std::ldexp(1.0f, -int(level));
  LevelCamera l;
  l.width = b.width >> level;
  l.height = b.height >> level;
  l.fx = b.fx * s;
  l.fy = b.fy * s;
  l.cx = (b.cx + 0.5f) * s - 0.5f;
  l.cy = (b.cy + 0.5f) * s - 0.5f;
  return l;
}

uint64_t depth_raw_bytes(const DepthPyramidConfig& c) {
  return (uint64_t(c.max_width) * c.max_height + 1) / 2 * 4;  // whole words
}
uint64_t depth_level_bytes(const DepthPyramidConfig& c, uint32_t level) { return std::max<uint64_t>(level_pixels(c, level), 1) * 4; }
uint64_t depth_normal_bytes(const DepthPyramidConfig& c, uint32_t level) { return std::max<uint64_t>(level_pixels(c, level), 1) * 16; }

Status check_depth_pyramid_config(const DepthPyramidConfig& c) {
  if (c.levels == 0 || c.levels > kMaxDepthLevels)
    return Status::error(StatusCode::kInvalidArgument, "depth pyramid: %u levels (1..%u)", c.levels, kMaxDepthLevels);
  if (c.bilateral_radius > 4) return Status(StatusCode::kInvalidArgument, "depth pyramid: bilateral radius over 4");
  if ((c.max_width >> (c.levels - 1)) < 4 || (c.max_height >> (c.levels - 1)) < 4)
    return Status::error(StatusCode::kInvalidArgument, "depth pyramid: %ux%u is too small for %u levels", c.max_width,
                         c.max_height, c.levels);
  if (uint64_t(c.max_width) * c.max_height > (1ull << 26))
    return Status(StatusCode::kInvalidArgument, "depth pyramid: more than 2^26 pixels");
  return Status::ok();
}

Status encode_depth_camera(const DepthPyramidConfig& c, const DepthCamera& f, DepthCameraBlock* out) {
  if (f.width == 0 || f.height == 0 || f.width > c.max_width || f.height > c.max_height)
    return Status::error(StatusCode::kInvalidArgument, "depth pyramid: a %ux%u frame, capacity %ux%u", f.width, f.height,
                         c.max_width, c.max_height);
  if ((f.width >> (c.levels - 1)) < 4 || (f.height >> (c.levels - 1)) < 4)
    return Status::error(StatusCode::kInvalidArgument, "depth pyramid: a %ux%u frame is too small for %u levels",
                         f.width, f.height, c.levels);
  const double v[] = {f.depth_shift, f.min_depth_m, f.max_depth_m, f.sigma_space_px, f.sigma_depth_m,
                      f.downsample_abs_m, f.downsample_rel, f.normal_jump_rel, f.fx, f.fy, f.cx, f.cy};
  for (double x : v)
    if (!std::isfinite(x)) return Status(StatusCode::kInvalidArgument, "depth pyramid: a camera value is not finite");
  if (!(f.depth_shift > 0) || !(f.fx > 0) || !(f.fy > 0) || !(f.sigma_space_px > 0) || !(f.sigma_depth_m > 0))
    return Status(StatusCode::kInvalidArgument, "depth pyramid: scale, focal lengths and sigmas must be positive");
  if (!(f.min_depth_m >= 0) || !(f.min_depth_m <= f.max_depth_m))
    return Status(StatusCode::kInvalidArgument, "depth pyramid: the depth range needs 0 <= min <= max");
  DepthCameraBlock b{};
  b.width = f.width;
  b.height = f.height;
  b.inv_shift = float(1.0 / f.depth_shift);
  b.min_depth = float(f.min_depth_m);
  b.max_depth = float(f.max_depth_m);
  b.space = float(1.0 / (2.0 * f.sigma_space_px * f.sigma_space_px));
  b.depth = float(1.0 / (2.0 * f.sigma_depth_m * f.sigma_depth_m));
  b.downsample_abs = float(f.downsample_abs_m);
  b.downsample_rel = float(f.downsample_rel);
  b.jump_rel = float(f.normal_jump_rel);
  b.fx = float(f.fx);
  b.fy = float(f.fy);
  b.cx = float(f.cx);
  b.cy = float(f.cy);
  *out = b;
  return Status::ok();
}

Status record_depth_convert(vk::GraphBuilder& g, const DepthPyramidConfig& c, vk::View raw, vk::View camera,
                            vk::View metres, vk::View filtered) {
  EP_RETURN_IF_ERROR(check_depth_pyramid_config(c));
  const Push push{0, uint32_t(level_pixels(c, 0))};
  const vk::Arg args[] = {vk::in(raw, depth_raw_bytes(c)), vk::in(camera, depth_camera_bytes()),
                          vk::out(metres, depth_level_bytes(c, 0)), vk::out(filtered, depth_level_bytes(c, 0))};
  return g.dispatch("depth_convert", {c.bilateral_radius}, args, &push, sizeof(push),
                    grid_1d(level_pixels(c, 0), kLocal));
}

Status record_depth_downsample(vk::GraphBuilder& g, const DepthPyramidConfig& c, uint32_t level, vk::View camera,
                               vk::View in, vk::View out) {
  EP_RETURN_IF_ERROR(check_depth_pyramid_config(c));
  if (level + 1 >= c.levels) return Status(StatusCode::kInvalidArgument, "depth pyramid: no level below the last");
  const Push push{level, uint32_t(level_pixels(c, level + 1))};
  const vk::Arg args[] = {vk::in(camera, depth_camera_bytes()), vk::in(in, depth_level_bytes(c, level)),
                          vk::out(out, depth_level_bytes(c, level + 1))};
  return g.dispatch("depth_downsample", {}, args, &push, sizeof(push), grid_1d(level_pixels(c, level + 1), kLocal));
}

Status record_depth_normals(vk::GraphBuilder& g, const DepthPyramidConfig& c, uint32_t level, vk::View camera,
                            vk::View depth, vk::View normals) {
  EP_RETURN_IF_ERROR(check_depth_pyramid_config(c));
  if (level >= c.levels) return Status(StatusCode::kInvalidArgument, "depth pyramid: no such level");
  const Push push{level, uint32_t(level_pixels(c, level))};
  const vk::Arg args[] = {vk::in(camera, depth_camera_bytes()), vk::in(depth, depth_level_bytes(c, level)),
                          vk::out(normals, depth_normal_bytes(c, level))};
  return g.dispatch("depth_normals", {}, args, &push, sizeof(push), grid_1d(level_pixels(c, level), kLocal));
}

// --- references ---------------------------------------------------------------------------------

namespace {

float to_metres(const DepthCameraBlock& b, uint16_t raw) {
  const float d = float(raw) * b.inv_shift;
  return raw != 0 && d >= b.min_depth && d <= b.max_depth ? d : 0.f;
}

}  // namespace

void depth_convert_reference(const DepthCameraBlock& b, uint32_t radius, const uint16_t* raw, float* metres,
                             float* filtered) {
  const int w = int(b.width), h = int(b.height), r = int(radius);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const float d = to_metres(b, raw[size_t(v) * w + u]);
      metres[size_t(v) * w + u] = d;
      if (d == 0.f) {
        filtered[size_t(v) * w + u] = 0.f;
        continue;
      }
      float sum = 0.f, weights = 0.f;
      for (int dv = -r; dv <= r; ++dv) {
        for (int du = -r; du <= r; ++du) {
          const int x = u + du, y = v + dv;
          if (x < 0 || y < 0 || x >= w || y >= h) continue;
          const float q = to_metres(b, raw[size_t(y) * w + x]);
          if (q == 0.f) continue;
          const float dz = q - d;
          const float wt = std::exp(-float(du * du + dv * dv) * b.space - dz * dz * b.depth);
          sum += wt * q;
          weights += wt;
        }
      }
      filtered[size_t(v) * w + u] = sum / weights;
    }
  }
}

void depth_downsample_reference(const DepthCameraBlock& b, uint32_t level, const float* in, float* out) {
  const uint32_t wi = b.width >> level, wo = b.width >> (level + 1), ho = b.height >> (level + 1);
  for (uint32_t v = 0; v < ho; ++v) {
    for (uint32_t u = 0; u < wo; ++u) {
      const float s[4] = {in[size_t(2 * v) * wi + 2 * u], in[size_t(2 * v) * wi + 2 * u + 1],
                          in[size_t(2 * v + 1) * wi + 2 * u], in[size_t(2 * v + 1) * wi + 2 * u + 1]};
      float m = 0.f;
      for (float x : s)
        if (x > 0.f && (m == 0.f || x < m)) m = x;
      float sum = 0.f, n = 0.f;
      if (m > 0.f) {
        const float limit = m + (b.downsample_abs + b.downsample_rel * m);
        for (float x : s)
          if (x > 0.f && x <= limit) sum += x, n += 1.f;
      }
      out[size_t(v) * wo + u] = n > 0.f ? sum / n : 0.f;
    }
  }
}

void depth_normals_reference(const DepthCameraBlock& b, uint32_t level, const float* depth, float* normals) {
  const LevelCamera c = level_camera(b, level);
  const int w = int(c.width), h = int(c.height);
  auto point = [&](int u, int v, float z, float* p) {
    p[0] = (float(u) - c.cx) * z / c.fx;
    p[1] = (float(v) - c.cy) * z / c.fy;
    p[2] = z;
  };
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      float* n = normals + (size_t(v) * w + u) * 4;
      n[0] = n[1] = n[2] = n[3] = 0.f;
      if (u == 0 || v == 0 || u == w - 1 || v == h - 1) continue;
      const float z = depth[size_t(v) * w + u];
      const float l = depth[size_t(v) * w + u - 1], r = depth[size_t(v) * w + u + 1];
      const float t = depth[size_t(v - 1) * w + u], bo = depth[size_t(v + 1) * w + u];
      if (z == 0.f || l == 0.f || r == 0.f || t == 0.f || bo == 0.f) continue;
      const float jump = b.jump_rel * z;
      if (std::abs(l - z) > jump || std::abs(r - z) > jump || std::abs(t - z) > jump || std::abs(bo - z) > jump) continue;
      float pl[3], pr[3], pt[3], pb[3], pc[3];
      point(u - 1, v, l, pl);
      point(u + 1, v, r, pr);
      point(u, v - 1, t, pt);
      point(u, v + 1, bo, pb);
      point(u, v, z, pc);
      const float dx[3] = {pr[0] - pl[0], pr[1] - pl[1], pr[2] - pl[2]};
      const float dy[3] = {pb[0] - pt[0], pb[1] - pt[1], pb[2] - pt[2]};
      float c3[3] = {dy[1] * dx[2] - dy[2] * dx[1], dy[2] * dx[0] - dy[0] * dx[2], dy[0] * dx[1] - dy[1] * dx[0]};
      const float len = std::sqrt(c3[0] * c3[0] + c3[1] * c3[1] + c3[2] * c3[2]);
      if (!(len > 0.f)) continue;
      float s = 1.f / len;
      if ((c3[0] * pc[0] + c3[1] * pc[1] + c3[2] * pc[2]) > 0.f) s = -s;
      n[0] = c3[0] * s;
      n[1] = c3[1] * s;
      n[2] = c3[2] * s;
      n[3] = 1.f;
    }
  }
}

}  // namespace ep::ops
