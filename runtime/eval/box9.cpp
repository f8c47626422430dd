#include "embodied/eval/box9.h"

#include <cmath>

namespace ep::eval {

Mat3 rotation_zxy(const Vec3& e) {
  const double ca = std::cos(e[0]), sa = std::sin(e[0]);
  const double cb = std::cos(e[1]), sb = std::sin(e[1]);
  const double cg = std::cos(e[2]), sg = std::sin(e[2]);
  const Mat3 rz = {{{ca, -sa, 0}, {sa, ca, 0}, {0, 0, 1}}};
  const Mat3 rx = {{{1, 0, 0}, {0, cb, -sb}, {0, sb, cb}}};
  const Mat3 ry = {{{cg, 0, sg}, {0, 1, 0}, {-sg, 0, cg}}};
  auto mul = [](const Mat3& a, const Mat3& b) {
    Mat3 m{};
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        for (int k = 0; k < 3; ++k) m[i][j] += a[i][k] * b[k][j];
    return m;
  };
  return mul(mul(rz, rx), ry);
}

std::array<Vec3, 8> box_corners(const Box9& box) {
  static constexpr int kBits[8][3] = {{0, 0, 0}, {0, 0, 1}, {0, 1, 1}, {0, 1, 0},
                                      {1, 0, 0}, {1, 0, 1}, {1, 1, 1}, {1, 1, 0}};
  const Mat3 r = rotation_zxy(box.euler_zxy);
  std::array<Vec3, 8> out{};
  for (int c = 0; c < 8; ++c) {
    Vec3 local;
    for (int k = 0; k < 3; ++k) local[k] = box.size[k] * (kBits[c][k] - 0.5);
    for (int i = 0; i < 3; ++i) {
      out[c][i] = box.center[i] + r[i][0] * local[0] + r[i][1] * local[1] + r[i][2] * local[2];
    }
  }
  return out;
}

double box_volume(const Box9& box) { return box.size[0] * box.size[1] * box.size[2]; }

Status check_box(const Box9& box, const char* what) {
  for (int k = 0; k < 3; ++k) {
    if (!std::isfinite(box.center[k]) || !std::isfinite(box.size[k]) || !std::isfinite(box.euler_zxy[k])) {
      return Status::error(StatusCode::kInvalidArgument, "%s: a centre, size or angle is not finite", what);
    }
    if (box.size[k] < 0) {
      return Status::error(StatusCode::kInvalidArgument, "%s: size[%d] = %g is negative", what, k, box.size[k]);
    }
  }
  return Status::ok();
}

}  // namespace ep::eval
