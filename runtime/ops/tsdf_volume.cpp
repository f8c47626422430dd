#include "embodied/ops/tsdf_volume.h"

#include <algorithm>
#include <cmath>

#include "embodied/ops/dispatch_grid.h"
#include "embodied/ops/prefix_scan.h"

namespace ep::ops {
namespace {

constexpr uint32_t kLocal = 64;
constexpr float kMinHeld = 0.5f;  // of the trilinear weight on voxels that hold a value
constexpr uint32_t kArgsOffset = 16;  // counts[4..6]: the integration's dispatch (binding offsets align to 16)

struct Push {
  uint32_t stride;
  uint32_t items;
  uint32_t level;
};

uint32_t sampled_pixels(const TsdfConfig& c, const DepthPyramidConfig& d) {
  const uint32_t s = c.mark_stride;
  return ((d.max_width + s - 1) / s) * ((d.max_height + s - 1) / s);
}

// Reference helpers: the shaders' float32 arithmetic, in the same order.
struct Vec3 {
  float x, y, z;
};

Vec3 transform(const float* m, Vec3 p) {
  Vec3 q;
  float* o = &q.x;
  for (int r = 0; r < 3; ++r) o[r] = ((m[4 * r] * p.x + m[4 * r + 1] * p.y) + m[4 * r + 2] * p.z) + m[4 * r + 3];
  return q;
}

float nearest(float f, float c, float qa, float qz) {
  float m = std::floor(f * qa / qz + c + 0.5f);
  for (int k = 0; k < 2; ++k) {
    const float e = f * qa - (m - c) * qz;
    if (e >= 0.5f * qz) m += 1.f;
    else if (e < -0.5f * qz) m -= 1.f;
  }
  return m;
}

int floor_div8(int v) { return v >> 3; }  // arithmetic shift: floor for negatives too

uint32_t slot_of(int bx, int by, int bz, int n) {
  auto m = [n](int b) { return b & (n - 1); };  // n a power of two
  return uint32_t((m(bx) * n + m(by)) * n + m(bz));
}

float tsdf_value(uint32_t word, float inv_scale) { return float(int16_t(uint16_t(word & 0xFFFFu))) * inv_scale; }

}  // namespace

uint64_t tsdf_voxel_bytes(const TsdfConfig& c) { return uint64_t(c.slots()) * kTsdfBlockVoxels * 4; }
uint64_t tsdf_tag_bytes(const TsdfConfig& c) { return uint64_t(c.slots()) * 16; }
uint64_t tsdf_list_bytes(const TsdfConfig& c) { return uint64_t(c.slots()) * 4; }

Status check_tsdf_config(const TsdfConfig& c) {
  if (c.blocks_per_axis < 2 || c.blocks_per_axis > 128 || (c.blocks_per_axis & (c.blocks_per_axis - 1)))
    return Status(StatusCode::kInvalidArgument, "tsdf: blocks per axis must be a power of two within 2..128");
  if (!(c.voxel_m > 0) || !std::isfinite(c.voxel_m)) return Status(StatusCode::kInvalidArgument, "tsdf: voxel size must be positive");
  if (c.mark_stride == 0 || c.mark_stride > 8) return Status(StatusCode::kInvalidArgument, "tsdf: mark stride within 1..8");
  if (c.raycast_samples < 2 || c.raycast_samples > 16) return Status(StatusCode::kInvalidArgument, "tsdf: 2..16 raycast samples");
  return Status::ok();
}

Status encode_tsdf_frame(const TsdfConfig& c, const DepthCameraBlock& camera, const TsdfFrame& f, TsdfFrameBlock* out) {
  EP_RETURN_IF_ERROR(check_tsdf_config(c));
  for (double v : f.camera_to_world)
    if (!std::isfinite(v)) return Status(StatusCode::kInvalidArgument, "tsdf: the pose is not finite");
  if (!(f.trunc_m > 0) || !std::isfinite(f.trunc_m) || !(f.max_depth_m > 0) || !std::isfinite(f.max_depth_m))
    return Status(StatusCode::kInvalidArgument, "tsdf: truncation and depth limit must be positive");
  if (f.max_weight == 0 || f.max_weight > kTsdfMaxWeight)
    return Status::error(StatusCode::kInvalidArgument, "tsdf: max weight %u outside 1..%u", f.max_weight, kTsdfMaxWeight);
  if (f.frame == 0 || f.frame > 0x7FFFFFFFu) return Status(StatusCode::kInvalidArgument, "tsdf: frame ids run 1..2^31-1");
  // world -> camera = [R^T | -R^T t], in float64 before rounding.
  const auto& m = f.camera_to_world;
  TsdfFrameBlock b{};
  for (int r = 0; r < 3; ++r) {
    double t = 0;
    for (int k = 0; k < 3; ++k) {
      b.cam_to_world[r * 4 + k] = float(m[r * 4 + k]);
      b.world_to_cam[r * 4 + k] = float(m[k * 4 + r]);
      t -= m[k * 4 + r] * m[k * 4 + 3];
    }
    b.cam_to_world[r * 4 + 3] = float(m[r * 4 + 3]);
    b.world_to_cam[r * 4 + 3] = float(t);
  }
  b.voxel = float(c.voxel_m);
  b.inv_voxel = float(1.0 / c.voxel_m);
  b.trunc = float(f.trunc_m);
  b.inv_trunc = float(1.0 / f.trunc_m);
  b.max_depth = float(f.max_depth_m);

  b.inv_fx0 = float(1.0 / camera.fx);
  b.inv_fy0 = float(1.0 / camera.fy);
  b.inv_scale = float(1.0 / 32767.0);
  b.frame = f.frame;
  b.blocks = c.blocks_per_axis;
  b.max_weight = f.max_weight;
  b.samples = c.raycast_samples;
  for (uint32_t w = 0; w <= kTsdfMaxWeight; ++w) b.reciprocal[w] = float(1.0 / double(w + 1));
  *out = b;
  return Status::ok();
}

Status record_tsdf_integrate(vk::GraphBuilder& g, const TsdfConfig& c, const DepthPyramidConfig& d, vk::View camera,
                             vk::View frame, vk::View metres, vk::View voxels, vk::View tags, vk::View list,
                             vk::View counts) {
  EP_RETURN_IF_ERROR(check_tsdf_config(c));
  EP_RETURN_IF_ERROR(check_depth_pyramid_config(d));
  const uint32_t items = sampled_pixels(c, d);
  const Push push{c.mark_stride, items, 0};
  const uint64_t mb = depth_level_bytes(d, 0);
  const vk::Arg mark[] = {vk::in(camera, depth_camera_bytes()), vk::in(frame, tsdf_frame_bytes()), vk::in(metres, mb),
                          vk::inout(tags, tsdf_tag_bytes(c)),   vk::out(list, tsdf_list_bytes(c)),
                          vk::inout(counts, kTsdfCountsBytes)};
  EP_RETURN_IF_ERROR(g.dispatch("tsdf_mark", {}, mark, &push, sizeof(push), grid_1d(items, kLocal)));
  const vk::Arg check[] = {vk::in(camera, depth_camera_bytes()), vk::in(frame, tsdf_frame_bytes()), vk::in(metres, mb),
                           vk::in(tags, tsdf_tag_bytes(c)), vk::inout(counts, kTsdfCountsBytes)};
  EP_RETURN_IF_ERROR(g.dispatch("tsdf_check", {}, check, &push, sizeof(push), grid_1d(items, kLocal)));
  EP_RETURN_IF_ERROR(record_indirect_args(g, counts, 0, 1, c.slots(), counts.at(kArgsOffset)));
  const vk::Arg integ[] = {vk::in(camera, depth_camera_bytes()), vk::in(frame, tsdf_frame_bytes()), vk::in(metres, mb),
                           vk::in(tags, tsdf_tag_bytes(c)), vk::in(list, tsdf_list_bytes(c)),
                           vk::inout(voxels, tsdf_voxel_bytes(c))};
  return g.dispatch_indirect("tsdf_integrate", {}, integ, &push, sizeof(push), counts.tensor, counts.offset + kArgsOffset);
}

Status record_tsdf_raycast(vk::GraphBuilder& g, const TsdfConfig& c, const DepthPyramidConfig& d, uint32_t level,
                           vk::View camera, vk::View frame, vk::View seed, vk::View voxels, vk::View tags,
                           vk::View model) {
  EP_RETURN_IF_ERROR(check_tsdf_config(c));
  EP_RETURN_IF_ERROR(check_depth_pyramid_config(d));
  if (level >= d.levels) return Status(StatusCode::kInvalidArgument, "tsdf: no such level");
  const uint32_t items = uint32_t(depth_level_bytes(d, level) / 4);
  const Push push{1, items, level};
  const vk::Arg args[] = {vk::in(camera, depth_camera_bytes()), vk::in(frame, tsdf_frame_bytes()),
                          vk::in(seed, depth_level_bytes(d, level)), vk::in(tags, tsdf_tag_bytes(c)),
                          vk::in(voxels, tsdf_voxel_bytes(c)), vk::out(model, depth_level_bytes(d, level))};
  return g.dispatch("tsdf_raycast", {}, args, &push, sizeof(push), grid_1d(items, kLocal));
}

void tsdf_integrate_reference(const TsdfConfig& c, const DepthCameraBlock& cam, const TsdfFrameBlock& f,
                              const float* metres, uint32_t* voxels, int32_t* tags, std::vector<uint32_t>* listed,
                              uint32_t* lost) {
  const int n = int(c.blocks_per_axis);
  const uint32_t w = cam.width, h = cam.height, s = c.mark_stride;
  listed->clear();
  *lost = 0;
  // The blocks each sampled pixel names, in the mark's order.
  auto for_each_block = [&](auto&& visit) {
    for (uint32_t v = 0; v < h; v += s) {
      for (uint32_t u = 0; u < w; u += s) {
        const float d = metres[v * w + u];
        if (!(d > 0.f && d <= f.max_depth)) continue;
        for (int k = -1; k <= 1; ++k) {
          const float z = d + float(k) * f.trunc;
          const Vec3 p{(float(u) - cam.cx) * z * f.inv_fx0, (float(v) - cam.cy) * z * f.inv_fy0, z};
          const Vec3 q = transform(f.cam_to_world, p);
          const int b[3] = {int(std::floor(q.x * f.inv_voxel * 0.125f)), int(std::floor(q.y * f.inv_voxel * 0.125f)),
                            int(std::floor(q.z * f.inv_voxel * 0.125f))};
          visit(b, slot_of(b[0], b[1], b[2], n));
        }
      }
    }
  };
  for_each_block([&](const int* b, uint32_t slot) {
    int32_t* tag = tags + size_t(slot) * 4;
    if (uint32_t(tag[3]) >= f.frame) return;  // claimed already this frame
    const bool clear = tag[3] == 0 || tag[0] != b[0] || tag[1] != b[1] || tag[2] != b[2];
    tag[0] = b[0], tag[1] = b[1], tag[2] = b[2], tag[3] = int32_t(f.frame);
    listed->push_back(slot | (clear ? 0x80000000u : 0u));
  });
  for_each_block([&](const int* b, uint32_t slot) {
    const int32_t* tag = tags + size_t(slot) * 4;
    *lost += tag[0] != b[0] || tag[1] != b[1] || tag[2] != b[2];
  });
  for (uint32_t entry : *listed) {
    const uint32_t slot = entry & 0x7FFFFFFFu;
    const int32_t* tag = tags + size_t(slot) * 4;
    for (uint32_t lz = 0; lz < 8; ++lz) {
      for (uint32_t ly = 0; ly < 8; ++ly) {
        for (uint32_t lx = 0; lx < 8; ++lx) {
          const size_t index = size_t(slot) * 512 + (lz * 8 + ly) * 8 + lx;
          const uint32_t old = (entry >> 31) ? 0u : voxels[index];
          uint32_t word = old;
          const Vec3 p{(float(tag[0] * 8 + int(lx)) + 0.5f) * f.voxel, (float(tag[1] * 8 + int(ly)) + 0.5f) * f.voxel,
                       (float(tag[2] * 8 + int(lz)) + 0.5f) * f.voxel};
          const Vec3 q = transform(f.world_to_cam, p);
          if (q.z > 0.f) {
            const float fu = nearest(cam.fx, cam.cx, q.x, q.z), fv = nearest(cam.fy, cam.cy, q.y, q.z);
            if (fu >= 0.f && fv >= 0.f && fu < float(w) && fv < float(h)) {
              const float d = metres[size_t(fv) * w + size_t(fu)];
              const float diff = d - q.z;
              if (d > 0.f && d <= f.max_depth && diff >= -f.trunc) {
                const uint32_t wt = old >> 16;
                const float fv2 = std::min(1.f, diff * f.inv_trunc);
                const float t = (tsdf_value(old, f.inv_scale) * float(wt) + fv2) * f.reciprocal[wt];
                const int ti = std::clamp(int(std::nearbyint(t * 32767.f)), -32767, 32767);
                word = (std::min(wt + 1, f.max_weight) << 16) | (uint32_t(ti) & 0xFFFFu);
              }
            }
          }
          voxels[index] = word;
        }
      }
    }
  }
}

void tsdf_raycast_reference(const TsdfConfig& c, const DepthCameraBlock& cam, const TsdfFrameBlock& f, uint32_t level,
                            const float* metres, const uint32_t* voxels, const int32_t* tags, float* model) {
  const int n = int(c.blocks_per_axis);
  auto sample = [&](Vec3 p, float* value) {
    const float g[3] = {p.x * f.inv_voxel - 0.5f, p.y * f.inv_voxel - 0.5f, p.z * f.inv_voxel - 0.5f};
    float g0[3], t[3];
    int i0[3];
    for (int k = 0; k < 3; ++k) g0[k] = std::floor(g[k]), t[k] = g[k] - g0[k], i0[k] = int(g0[k]);
    float sum = 0.f, held = 0.f;
    for (int cn = 0; cn < 8; ++cn) {
      const int o[3] = {cn & 1, (cn >> 1) & 1, cn >> 2};
      const int vc[3] = {i0[0] + o[0], i0[1] + o[1], i0[2] + o[2]};
      const int b[3] = {floor_div8(vc[0]), floor_div8(vc[1]), floor_div8(vc[2])};
      const uint32_t slot = slot_of(b[0], b[1], b[2], n);
      const int32_t* tag = tags + size_t(slot) * 4;
      if (tag[3] == 0 || tag[0] != b[0] || tag[1] != b[1] || tag[2] != b[2]) continue;
      const uint32_t word = voxels[size_t(slot) * 512 + ((vc[2] & 7) * 8 + (vc[1] & 7)) * 8 + (vc[0] & 7)];
      if ((word >> 16) == 0u) continue;
      const float wgt = ((o[0] ? t[0] : 1.f - t[0]) * (o[1] ? t[1] : 1.f - t[1])) * (o[2] ? t[2] : 1.f - t[2]);
      sum += wgt * tsdf_value(word, f.inv_scale);
      held += wgt;
    }
    if (!(held >= kMinHeld)) return false;
    *value = sum / held;
    return true;
  };
  const LevelCamera lc = level_camera(cam, level);
  const float s = std::ldexp(1.0f, int(level));
  const uint32_t w = lc.width, h = lc.height;
  for (uint32_t v = 0; v < h; ++v) {
    for (uint32_t u = 0; u < w; ++u) {
      const float d = metres[v * w + u];
      float result = 0.f;
      if (d > 0.f && d <= f.max_depth) {
        const Vec3 ray{(float(u) - lc.cx) * (f.inv_fx0 * s), (float(v) - lc.cy) * (f.inv_fy0 * s), 1.f};
        auto at = [&](float z, float* value) { return sample(transform(f.cam_to_world, Vec3{ray.x * z, ray.y * z, ray.z * z}), value); };
        float za = d, fa = 0.f;
        bool ok = at(za, &fa);
        float zb = za, fb = fa;
        for (uint32_t k = 1; ok && k < f.samples; ++k) {
          const float zn = std::clamp(zb + fb * f.trunc + (fb > 0.f ? 0.5f : -0.5f) * f.voxel, d - f.trunc, d + f.trunc);
          za = zb;
          fa = fb;
          zb = zn;
          ok = at(zb, &fb);
          if (ok && (fa > 0.f) != (fb > 0.f)) break;
        }
        if (ok && (fa > 0.f) != (fb > 0.f) && ((za < zb) == (fa > 0.f))) result = za + (zb - za) * (fa / (fa - fb));
      }
      model[v * w + u] = result;
    }
  }
}

}  // namespace ep::ops
