// The host side of one ICP step: the device's partial sums (ops/icp_reduce.h) added in float64,
// the 6x6 normal equations solved, and the increment applied as a rigid motion.
//
// The increment xi = (omega, v) moves model-camera points as q -> exp(xi) q (rotation vector
// omega, translation v); it solves (H + damping I) xi = -g, damping = 1e-9 trace(H) / 6, so a
// direction the geometry does not constrain (a lone plane) stays put instead of running off.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <span>

#include "embodied/core/status.h"

namespace ep::odometry {

struct IcpSystem {
  Eigen::Matrix<double, 6, 6> hessian = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> gradient = Eigen::Matrix<double, 6, 1>::Zero();
  double weighted_squares = 0, squares = 0;
  uint64_t inliers = 0, valid_source = 0;
  double rms_m() const;  // of the inliers' residuals
};

// `partials`: rows of ops::kIcpSums floats, one per workgroup.
IcpSystem sum_partials(std::span<const float> partials);

// kFailedPrecondition with fewer than 6 inliers or a system without a finite solution.
Expected<Eigen::Matrix<double, 6, 1>> solve_increment(const IcpSystem& s);

// exp of a twist (omega, v) as a 4x4 rigid motion (Rodrigues, with the SE(3) V matrix).
Eigen::Matrix4d se3_exp(const Eigen::Matrix<double, 6, 1>& xi);

// The rotation of `m` made orthonormal again (nearest rotation, by SVD): products of many
// float64 increments drift off SO(3) slowly.
void reorthonormalise(Eigen::Matrix4d* m);

}  // namespace ep::odometry
