#include "embodied/odometry/icp_solver.h"

#include <Eigen/Dense>

#include <cmath>

#include "embodied/ops/icp_reduce.h"

namespace ep::odometry {

double IcpSystem::rms_m() const { return inliers ? std::sqrt(squares / double(inliers)) : 0.0; }

IcpSystem sum_partials(std::span<const float> partials) {
  double s[ops::kIcpSums] = {};
  const size_t rows = partials.size() / ops::kIcpSums;
  for (size_t r = 0; r < rows; ++r)
    for (uint32_t k = 0; k < ops::kIcpSums; ++k) s[k] += partials[r * ops::kIcpSums + k];
  IcpSystem out;
  int k = 0;
  for (int a = 0; a < 6; ++a) {
    for (int b = a; b < 6; ++b) {
      out.hessian(a, b) = out.hessian(b, a) = s[ops::kIcpHessian + k++];
    }
    out.gradient(a) = s[ops::kIcpGradient + a];
  }
  out.weighted_squares = s[ops::kIcpWeightedSquares];
  out.squares = s[ops::kIcpSquares];
  out.inliers = uint64_t(std::llround(s[ops::kIcpInliers]));
  out.valid_source = uint64_t(std::llround(s[ops::kIcpValidSource]));
  return out;
}

Expected<Eigen::Matrix<double, 6, 1>> solve_increment(const IcpSystem& s) {
  if (s.inliers < 6) return Status::error(StatusCode::kFailedPrecondition, "icp: %llu inliers", (unsigned long long)s.inliers);
  if (!s.hessian.allFinite() || !s.gradient.allFinite())
    return Status(StatusCode::kFailedPrecondition, "icp: the normal equations are not finite");
  Eigen::Matrix<double, 6, 6> h = s.hessian;
  h.diagonal().array() += 1e-9 * h.trace() / 6.0;
  const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(h);
  if (ldlt.info() != Eigen::Success) return Status(StatusCode::kFailedPrecondition, "icp: the normal equations are singular");
  const Eigen::Matrix<double, 6, 1> xi = ldlt.solve(-s.gradient);
  if (!xi.allFinite()) return Status(StatusCode::kFailedPrecondition, "icp: the increment is not finite");
  return xi;
}

Eigen::Matrix4d se3_exp(const Eigen::Matrix<double, 6, 1>& xi) {
  const Eigen::Vector3d w = xi.head<3>(), v = xi.tail<3>();
  const double theta = w.norm();
  Eigen::Matrix3d wx;
  wx << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity(), vm = Eigen::Matrix3d::Identity();
  if (theta > 1e-10) {
    const double a = std::sin(theta) / theta, b = (1 - std::cos(theta)) / (theta * theta),
                 c = (theta - std::sin(theta)) / (theta * theta * theta);
    r += a * wx + b * wx * wx;
    vm += b * wx + c * wx * wx;
  } else {
    r += wx;
    vm += 0.5 * wx;
  }
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = r;
  m.topRightCorner<3, 1>() = vm * v;
  return m;
}

void reorthonormalise(Eigen::Matrix4d* m) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(m->topLeftCorner<3, 3>(), Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d r = svd.matrixU() * svd.matrixV().transpose();
  if (r.determinant() < 0) {
    Eigen::Matrix3d u = svd.matrixU();
    u.col(2) *= -1;
    r = u * svd.matrixV().transpose();
  }
  m->topLeftCorner<3, 3>() = r;
}

}  // namespace ep::odometry
