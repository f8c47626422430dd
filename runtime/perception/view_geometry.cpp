#include "embodied/perception/view_geometry.h"

#include <Eigen/Dense>
#include <cmath>

#include "embodied/perception/ordered_product.h"

namespace ep::perception {
namespace {

// The row-major std::array storage the frame inputs carry, seen as Eigen matrices (no copies).
using Row4d = Eigen::Matrix<double, 4, 4, Eigen::RowMajor>;
using Row4f = Eigen::Matrix<float, 4, 4, Eigen::RowMajor>;

Eigen::Map<const Row4d> as_eigen(const Mat4d& m) { return Eigen::Map<const Row4d>(m.data()); }
Eigen::Map<Row4d> as_eigen(Mat4d& m) { return Eigen::Map<Row4d>(m.data()); }
Eigen::Map<Row4f> as_eigen(Mat4f& m) { return Eigen::Map<Row4f>(m.data()); }

}  // namespace

Mat4d multiply(const Mat4d& a, const Mat4d& b) {
  Mat4d m;
  as_eigen(m).noalias() = as_eigen(a) * as_eigen(b);
  return m;
}

Expected<Mat4d> invert(const Mat4d& m) {
  const Eigen::FullPivLU<Eigen::Matrix4d> lu(as_eigen(m));
  if (!lu.isInvertible()) return Status(StatusCode::kInvalidArgument, "matrix is not invertible");
  Mat4d out;
  as_eigen(out) = lu.inverse();
  return out;
}

Expected<Mat4f> projection_matrix(const Mat4d& cam2img, const Mat4d& axis_align, const Mat4d& cam2global) {
  EP_ASSIGN_OR_RETURN(const Mat4d e64, invert(multiply(axis_align, cam2global)));
  const Row4f k = as_eigen(cam2img).cast<float>();
  const Row4f e = as_eigen(e64).cast<float>();
  // float32 K E summed in a fixed order (ordered_product.h says why), not as `k * e`.
  Mat4f p;
  as_eigen(p) = ordered_product(k, e);
  return p;
}

Status check_rigid(const Mat4d& pose, double tol, const char* what) {
  const auto m = as_eigen(pose);
  if (!m.allFinite()) return Status::error(StatusCode::kInvalidArgument, "%s has a non-finite entry", what);
  if ((m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > tol) {
    return Status::error(StatusCode::kInvalidArgument, "%s: last row is not (0, 0, 0, 1)", what);
  }
  const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
  const double off = (r * r.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (off > tol) {
    return Status::error(StatusCode::kInvalidArgument, "%s: rotation is not orthonormal (R R^T off by %.3g)", what, off);
  }
  const double det = r.determinant();
  if (std::fabs(det - 1.0) > tol) return Status::error(StatusCode::kInvalidArgument, "%s: rotation determinant %.6f, not +1", what, det);
  return Status::ok();
}

}  // namespace ep::perception
