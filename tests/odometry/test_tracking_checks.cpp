// The tracking-loss rules on their own.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cstring>

#include "embodied/odometry/icp_solver.h"
#include "embodied/odometry/tracking_checks.h"

namespace ep::odometry {
namespace {

IcpOutcome good() {
  IcpOutcome o;
  o.valid_source = 100000;
  o.inliers = 80000;
  o.rms_m = 0.004;
  o.step.topRightCorner<3, 1>() = Eigen::Vector3d(0.01, 0, 0);
  return o;
}

bool says(const Status& s, const char* what) { return !s.is_ok() && std::strstr(s.message(), what) != nullptr; }

TEST(TrackingChecks, EachBound) {
  const TrackingBounds b;
  EXPECT_TRUE(check_tracking(b, good()).is_ok());
  IcpOutcome o = good();
  o.valid_source = 10;
  o.inliers = 10;
  EXPECT_TRUE(says(check_tracking(b, o), "pixels with depth"));
  o = good();
  o.inliers = 20000;  // 20 %
  EXPECT_TRUE(says(check_tracking(b, o), "match the model"));
  o = good();
  o.rms_m = 0.05;
  EXPECT_TRUE(says(check_tracking(b, o), "residual"));
  o = good();
  o.step.topRightCorner<3, 1>() = Eigen::Vector3d(0.5, 0, 0);
  EXPECT_TRUE(says(check_tracking(b, o), "a step of 0.500 m"));
  o.frames_since_tracked = 2;  // two frames' worth of motion is allowed after a refusal
  EXPECT_TRUE(check_tracking(b, o).is_ok());
  o = good();
  o.step.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitY()).toRotationMatrix();  // 40 degrees
  EXPECT_TRUE(says(check_tracking(b, o), "degrees"));
  o.rms_m = NAN;
  EXPECT_FALSE(check_tracking(b, o).is_ok());
}

TEST(IcpSolver, SolvesAndExponentiates) {
  // A system whose solution is a known twist: H = I, g = -xi.
  IcpSystem s;
  s.hessian.setIdentity();
  Eigen::Matrix<double, 6, 1> xi;
  xi << 0.01, -0.02, 0.03, 0.1, 0.2, -0.3;
  s.gradient = -xi;
  s.inliers = 100;
  auto got = solve_increment(s);
  ASSERT_TRUE(got.has_value());
  EXPECT_TRUE((*got - xi).norm() < 1e-6);
  // exp: a pure rotation about z by 90 degrees; a pure translation.
  Eigen::Matrix<double, 6, 1> rot = Eigen::Matrix<double, 6, 1>::Zero();
  rot(2) = M_PI / 2;
  const Eigen::Matrix4d r = se3_exp(rot);
  const Eigen::Matrix3d want = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_TRUE((r.topLeftCorner<3, 3>() - want).cwiseAbs().maxCoeff() < 1e-12);
  Eigen::Matrix<double, 6, 1> tr = Eigen::Matrix<double, 6, 1>::Zero();
  tr.tail<3>() = Eigen::Vector3d(1, 2, 3);
  EXPECT_TRUE((se3_exp(tr).topRightCorner<3, 1>() - Eigen::Vector3d(1, 2, 3)).norm() < 1e-12);
  s.inliers = 3;
  EXPECT_FALSE(solve_increment(s).has_value());
  s.inliers = 100;
  s.hessian(0, 0) = NAN;
  EXPECT_FALSE(solve_increment(s).has_value());
}

}  // namespace
}  // namespace ep::odometry
