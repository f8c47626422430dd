#include "embodied/ops/icp_reduce.h"

#include <algorithm>
#include <cmath>

namespace ep::ops {
namespace {

constexpr uint32_t kLocal = 128;

struct Push {
  uint32_t level, model_level;
  uint32_t rows_per_group;
};

}  // namespace

uint32_t icp_rows_per_group(uint32_t rows) { return std::max<uint32_t>(1, (rows + kIcpTargetGroups - 1) / kIcpTargetGroups); }
uint32_t icp_groups(uint32_t rows) {
  const uint32_t r = icp_rows_per_group(rows);
  return std::max<uint32_t>(1, (rows + r - 1) / r);
}

Status encode_icp_step(const DepthCameraBlock& camera, const IcpStep& s, IcpStepBlock* out) {
  for (double v : s.source_to_model)
    if (!std::isfinite(v)) return Status(StatusCode::kInvalidArgument, "icp: the pose is not finite");
  if (!(s.max_distance_m > 0) || !std::isfinite(s.max_distance_m) || !(s.huber_m > 0) || !std::isfinite(s.huber_m) ||
      !(s.min_normal_cos >= -1 && s.min_normal_cos <= 1))
    return Status(StatusCode::kInvalidArgument, "icp: gates must be positive (cosine within [-1, 1])");
  IcpStepBlock b{};
  for (int i = 0; i < 12; ++i) b.rt[i] = float(s.source_to_model[i]);
  b.max_distance2 = float(s.max_distance_m * s.max_distance_m);
  b.min_normal_cos = float(s.min_normal_cos);
  b.huber = float(s.huber_m);
  b.inv_fx0 = float(1.0 / camera.fx);
  b.inv_fy0 = float(1.0 / camera.fy);
  *out = b;
  return Status::ok();
}

Status record_icp_reduce(vk::GraphBuilder& g, const DepthPyramidConfig& c, uint32_t level, uint32_t model_level,
                         vk::View camera, vk::View step, vk::View source_depth, vk::View source_normals,
                         vk::View model_depth, vk::View model_normals, vk::View partials) {
  EP_RETURN_IF_ERROR(check_depth_pyramid_config(c));
  if (level >= c.levels || model_level >= c.levels || model_level < level)
    return Status(StatusCode::kInvalidArgument, "icp: no such level (or a model finer than the source)");
  const uint32_t rows = c.max_height >> level;
  const uint32_t groups = icp_groups(rows);
  const Push push{level, model_level, icp_rows_per_group(rows)};
  const vk::Arg args[] = {vk::in(camera, depth_camera_bytes()),        vk::in(step, icp_step_bytes()),
                          vk::in(source_depth, depth_level_bytes(c, level)), vk::in(source_normals, depth_normal_bytes(c, level)),
                          vk::in(model_depth, depth_level_bytes(c, model_level)),
                          vk::in(model_normals, depth_normal_bytes(c, model_level)),
                          vk::out(partials, icp_partial_bytes(rows))};
  return g.dispatch("icp_reduce", {}, args, &push, sizeof(push), {groups, 1, 1});
}

std::array<double, kIcpSums> icp_reduce_reference(const DepthCameraBlock& camera, const IcpStepBlock& s,
                                                  uint32_t level, uint32_t model_level, const float* sd,
                                                  const float* sn, const float* md, const float* mn) {
  std::array<double, kIcpSums> sums{};
  const LevelCamera c = level_camera(camera, level), cm = level_camera(camera, model_level);
  const float scale = std::ldexp(1.0f, int(level)), scale_m = std::ldexp(1.0f, int(model_level));
  const float inv_fx = s.inv_fx0 * scale, inv_fy = s.inv_fy0 * scale;
  const float inv_fxm = s.inv_fx0 * scale_m, inv_fym = s.inv_fy0 * scale_m;
  const int w = int(c.width), h = int(c.height), wm = int(cm.width), hm = int(cm.height);
  const float* rt = s.rt;
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const size_t i = size_t(v) * w + u;
      const float z = sd[i];
      if (!(z > 0.f) || sn[i * 4 + 3] != 1.f) continue;
      sums[kIcpValidSource] += 1;
      const float p[3] = {(float(u) - c.cx) * z * inv_fx, (float(v) - c.cy) * z * inv_fy, z};
      float q[3];
      for (int r = 0; r < 3; ++r) q[r] = ((rt[4 * r] * p[0] + rt[4 * r + 1] * p[1]) + rt[4 * r + 2] * p[2]) + rt[4 * r + 3];
      if (!(q[2] > 0.f)) continue;
      // Nearest pixel centre, settled by multiplications.
      auto nearest = [&](float f, float cc, float qa) {
        float m = std::floor(f * qa / q[2] + cc + 0.5f);
        for (int k = 0; k < 2; ++k) {
          const float e = f * qa - (m - cc) * q[2];
          if (e >= 0.5f * q[2]) m += 1.f;
          else if (e < -0.5f * q[2]) m -= 1.f;
        }
        return m;
      };
      const float fu = nearest(cm.fx, cm.cx, q[0]), fv = nearest(cm.fy, cm.cy, q[1]);
      if (!(fu >= 0.f && fv >= 0.f && fu < float(wm) && fv < float(hm))) continue;
      const size_t j = size_t(fv) * wm + size_t(fu);
      const float zm = md[j];
      if (!(zm > 0.f) || mn[j * 4 + 3] != 1.f) continue;
      const float m[3] = {(fu - cm.cx) * zm * inv_fxm, (fv - cm.cy) * zm * inv_fym, zm};
      const float d[3] = {q[0] - m[0], q[1] - m[1], q[2] - m[2]};
      if ((d[0] * d[0] + d[1] * d[1]) + d[2] * d[2] > s.max_distance2) continue;
      const float* nm = mn + j * 4;
      const float* ns = sn + i * 4;
      float nr[3];
      for (int r = 0; r < 3; ++r) nr[r] = (rt[4 * r] * ns[0] + rt[4 * r + 1] * ns[1]) + rt[4 * r + 2] * ns[2];
      if ((nm[0] * nr[0] + nm[1] * nr[1]) + nm[2] * nr[2] < s.min_normal_cos) continue;
      const double res = (double(nm[0]) * d[0] + double(nm[1]) * d[1]) + double(nm[2]) * d[2];
      const double wt = std::abs(res) <= s.huber ? 1.0 : s.huber / std::abs(res);
      const double jac[6] = {double(q[1]) * nm[2] - double(q[2]) * nm[1], double(q[2]) * nm[0] - double(q[0]) * nm[2],
                             double(q[0]) * nm[1] - double(q[1]) * nm[0], nm[0], nm[1], nm[2]};
      int k = 0;
      for (int a = 0; a < 6; ++a)
        for (int b = a; b < 6; ++b) sums[kIcpHessian + k++] += wt * jac[a] * jac[b];
      for (int a = 0; a < 6; ++a) sums[kIcpGradient + a] += wt * jac[a] * res;
      sums[kIcpWeightedSquares] += wt * res * res;
      sums[kIcpInliers] += 1;
      sums[kIcpSquares] += res * res;
    }
  }
  return sums;
}

}  // namespace ep::ops
