#include "embodied/perception/view_geometry.h"

#include <Eigen/Dense>
#include <cmath>

namespace ep::perception {

Mat4d multiply(const Mat4d& a, const Mat4d& b) {
  Mat4d m{};
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) {
      double s = a[i * 4] * b[j];
      for (int k = 1; k < 4; ++k) s += a[i * 4 + k] * b[k * 4 + j];
      m[i * 4 + j] = s;
    }
  return m;
}

Expected<Mat4d> invert(const Mat4d& m) {
  Eigen::Matrix4d e;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) e(i, j) = m[i * 4 + j];
  Eigen::FullPivLU<Eigen::Matrix4d> lu(e);
  if (!lu.isInvertible()) return Status(StatusCode::kInvalidArgument, "matrix is not invertible");
  const Eigen::Matrix4d inv = lu.inverse();
  Mat4d out;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) out[i * 4 + j] = inv(i, j);
  return out;
}

Expected<Mat4f> projection_matrix(const Mat4d& cam2img, const Mat4d& axis_align, const Mat4d& cam2global) {
  EP_ASSIGN_OR_RETURN(Mat4d e, invert(multiply(axis_align, cam2global)));
  Mat4f k, e32, p{};
  for (int i = 0; i < 16; ++i) k[i] = static_cast<float>(cam2img[i]), e32[i] = static_cast<float>(e[i]);
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) {
      float s = k[i * 4] * e32[j];
      for (int kk = 1; kk < 4; ++kk) s += k[i * 4 + kk] * e32[kk * 4 + j];
      p[i * 4 + j] = s;
    }
  return p;
}

Status check_rigid(const Mat4d& m, double tol, const char* what) {
  for (double v : m) {
    if (!std::isfinite(v)) return Status::error(StatusCode::kInvalidArgument, "%s has a non-finite entry", what);
  }
  if (std::fabs(m[12]) > tol || std::fabs(m[13]) > tol || std::fabs(m[14]) > tol || std::fabs(m[15] - 1.0) > tol) {
    return Status::error(StatusCode::kInvalidArgument, "%s: last row is not (0, 0, 0, 1)", what);
  }
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      double d = 0;
      for (int k = 0; k < 3; ++k) d += m[i * 4 + k] * m[j * 4 + k];
      if (std::fabs(d - (i == j ? 1.0 : 0.0)) > tol) {
        return Status::error(StatusCode::kInvalidArgument, "%s: rotation is not orthonormal (R R^T off by %.3g)", what,
                             std::fabs(d - (i == j ? 1.0 : 0.0)));
      }
    }
  const double det = m[0] * (m[5] * m[10] - m[6] * m[9]) - m[1] * (m[4] * m[10] - m[6] * m[8]) +
                     m[2] * (m[4] * m[9] - m[5] * m[8]);
  if (std::fabs(det - 1.0) > tol) return Status::error(StatusCode::kInvalidArgument, "%s: rotation determinant %.6f, not +1", what, det);
  return Status::ok();
}

}  // namespace ep::perception
