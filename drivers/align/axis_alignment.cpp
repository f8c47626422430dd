#include "embodied/drivers/align/axis_alignment.h"

#include <algorithm>
#include <cmath>

#include "embodied/drivers/recorded/text_numbers.h"

namespace ep::drivers {

Expected<Eigen::Matrix3d> up_rotation(const Eigen::Vector3d& g) {
  const double norm = std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
  if (!std::isfinite(norm) || norm == 0.0)
    return Status::error(StatusCode::kInvalidArgument, "gravity / up direction must be a finite non-zero 3-vector");
  const double u[3] = {-g[0] / norm, -g[1] / norm, -g[2] / norm};
  const double v[3] = {u[1], -u[0], 0.0};  // u x e_z
  const double c = u[2];
  const double s2 = v[0] * v[0] + v[1] * v[1];
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  if (s2 < AlignmentRule::kParallelTolerance) {
    if (c <= 0) r = Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();
    return r;
  }
  const double vx[3][3] = {{0.0, -v[2], v[1]}, {v[2], 0.0, -v[0]}, {-v[1], v[0], 0.0}};
  const double k = (1.0 - c) / s2;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      const double vx2 = (vx[i][0] * vx[0][j] + vx[i][1] * vx[1][j]) + vx[i][2] * vx[2][j];
      r(i, j) = ((i == j ? 1.0 : 0.0) + vx[i][j]) + vx2 * k;
    }
  }
  return r;
}

Eigen::Matrix4d matmul4_ordered(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) {
  Eigen::Matrix4d out;
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) {
      double s = a(i, 0) * b(0, j);
      s = s + a(i, 1) * b(1, j);
      s = s + a(i, 2) * b(2, j);
      s = s + a(i, 3) * b(3, j);
      out(i, j) = s;
    }
  }
  return out;
}

void append_heights(const uint16_t* depth, uint32_t width, uint32_t height, double depth_shift,
                    const Eigen::Matrix4d& k, const Eigen::Matrix4d& m, std::vector<double>* heights) {
  const double fx = k(0, 0), fy = k(1, 1), cx = k(0, 2), cy = k(1, 2);
  for (uint32_t v = 0; v < height; ++v) {
    for (uint32_t u = 0; u < width; ++u) {
      const uint16_t raw = depth[size_t(v) * width + u];
      if (raw == 0) continue;
      const double d = double(raw) / depth_shift;
      const double x = ((double(u) - cx) * d) / fx;
      const double y = ((double(v) - cy) * d) / fy;
      heights->push_back(((m(2, 0) * x + m(2, 1) * y) + m(2, 2) * d) + m(2, 3));
    }
  }
}

double floor_height(std::vector<double>& z) {
  if (z.empty()) return 0.0;
  const size_t k = size_t(std::floor(AlignmentRule::kFloorPercentile * double(z.size() - 1)));
  std::nth_element(z.begin(), z.begin() + long(k), z.end());
  return z[k];
}

Eigen::Matrix4d gravity_alignment(const Eigen::Matrix3d& r, const Eigen::Matrix4d& first_cam2global, double floor) {
  Eigen::Matrix4d rot4 = Eigen::Matrix4d::Identity();
  rot4.topLeftCorner<3, 3>() = r;
  const Eigen::Matrix4d first = matmul4_ordered(rot4, first_cam2global);
  Eigen::Matrix4d a = rot4;
  a(0, 3) = -first(0, 3);
  a(1, 3) = -first(1, 3);
  a(2, 3) = -floor;
  return a;
}

Expected<Eigen::Vector3d> parse_up_axis(std::string_view s) {
  s = text::trim(s);
  if (s.size() == 1 || s.size() == 2) {
    double sign = 1;
    if (s.size() == 2) {
      if (s[0] != '+' && s[0] != '-')
        return Status::error(StatusCode::kInvalidArgument, "up axis '%.*s': use +x, -y, z, ... or three numbers",
                             int(s.size()), s.data());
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
    return Status::error(StatusCode::kInvalidArgument, "up axis '%.*s': use +x, -y, z, ... or three numbers",
                         int(s.size()), s.data());
  const Eigen::Vector3d up(v[0], v[1], v[2]);
  if (!std::isfinite(up.norm()) || up.norm() == 0) return Status::error(StatusCode::kInvalidArgument, "up axis is zero");
  return up;
}

}  // namespace ep::drivers
