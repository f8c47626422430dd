#include "align/axis_alignment.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "core/log.h"
#include "recorded/text_numbers.h"

namespace ep::drivers {

Expected<Eigen::Matrix3d> up_alignment_rotation(const Eigen::Vector3d& up_raw, const Eigen::Matrix4d& first_cam2global) {
  const double n = up_raw.norm();
  if (!std::isfinite(n) || n < 1e-9) return Status::error(StatusCode::kInvalidArgument, "up direction is zero or not finite");
  const Eigen::Vector3d z = up_raw / n;
  Eigen::Vector3d forward = first_cam2global.block<3, 1>(0, 2);
  Eigen::Vector3d y = forward - forward.dot(z) * z;
  if (y.norm() < 1e-3) {
    const Eigen::Vector3d image_up = -first_cam2global.block<3, 1>(0, 1);
    y = image_up - image_up.dot(z) * z;
  }
  if (y.norm() < 1e-9) return Status::error(StatusCode::kInvalidArgument, "first camera gives no horizontal direction");
  y.normalize();
  const Eigen::Vector3d x = y.cross(z);
  Eigen::Matrix3d r;
  r.row(0) = x.transpose();
  r.row(1) = y.transpose();
  r.row(2) = z.transpose();
  return r;
}

Expected<Eigen::Matrix4d> build_up_alignment(const Eigen::Vector3d& up_raw, const Eigen::Matrix4d& first_cam2global,
                                             std::span<const Eigen::Vector3d> floor_points_raw) {
  EP_ASSIGN_OR_RETURN(Eigen::Matrix3d r, up_alignment_rotation(up_raw, first_cam2global));
  const Eigen::Vector3d c0 = r * first_cam2global.block<3, 1>(0, 3);
  double floor_z;
  if (floor_points_raw.empty()) {
    floor_z = c0.z() - 1.5;
    EP_LOG_INFO("axis alignment: no depth for the floor estimate; floor put 1.5 m below the first camera");
  } else {
    std::vector<double> heights;
    heights.reserve(floor_points_raw.size());
    for (const Eigen::Vector3d& p : floor_points_raw) heights.push_back(r.row(2).dot(p));
    const size_t k = size_t(AlignmentRule::kFloorPercentile * double(heights.size() - 1));
    std::nth_element(heights.begin(), heights.begin() + long(k), heights.end());
    floor_z = heights[k];
  }
  Eigen::Matrix4d a = Eigen::Matrix4d::Identity();
  a.topLeftCorner<3, 3>() = r;
  a.topRightCorner<3, 1>() = Eigen::Vector3d(-c0.x(), -c0.y(), -floor_z);
  return a;
}

void sample_floor_points(const uint16_t* depth, uint32_t width, uint32_t height, float depth_shift,
                         const Eigen::Matrix4d& k, const Eigen::Matrix4d& cam2global,
                         std::vector<Eigen::Vector3d>* out) {
  const Eigen::Matrix3d k_inv = k.topLeftCorner<3, 3>().inverse();
  const Eigen::Matrix3d r = cam2global.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = cam2global.topRightCorner<3, 1>();
  for (uint32_t v = 0; v < height; v += AlignmentRule::kPixelStride) {
    for (uint32_t u = 0; u < width; u += AlignmentRule::kPixelStride) {
      const double d = depth[size_t(v) * width + u] / double(depth_shift);
      if (d < AlignmentRule::kMinDepthM || d > AlignmentRule::kMaxDepthM) continue;
      const Eigen::Vector3d p_cam = k_inv * Eigen::Vector3d(u * d, v * d, d);
      out->push_back(r * p_cam + t);
    }
  }
}

Expected<Eigen::Vector3d> parse_up_axis(std::string_view s) {
  s = text::trim(s);
  if (s.size() == 1 || s.size() == 2) {
    double sign = 1;
    if (s.size() == 2) {
      if (s[0] != '+' && s[0] != '-') return Status::error(StatusCode::kInvalidArgument, "up axis '%.*s': use +x, -y, z, ... or three numbers", int(s.size()), s.data());
      sign = s[0] == '-' ? -1 : 1;
      s.remove_prefix(1);
    }
    Eigen::Vector3d v = Eigen::Vector3d::Zero();
    const int axis = s[0] == 'x' ? 0 : s[0] == 'y' ? 1 : s[0] == 'z' ? 2 : -1;
    if (axis < 0) return Status::error(StatusCode::kInvalidArgument, "up axis '%c' is not x, y or z", s[0]);
    v[axis] = sign;
    return v;
  }
  double v[3];
  int count = 0;
  if (!text::parse_numbers(s, v, 3, &count) || count != 3)
    return Status::error(StatusCode::kInvalidArgument, "up axis '%.*s': use +x, -y, z, ... or three numbers", int(s.size()), s.data());
  const Eigen::Vector3d up(v[0], v[1], v[2]);
  if (!std::isfinite(up.norm()) || up.norm() < 1e-9) return Status::error(StatusCode::kInvalidArgument, "up axis is zero");
  return up.normalized();
}

}  // namespace ep::drivers
