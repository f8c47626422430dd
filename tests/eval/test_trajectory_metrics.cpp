// The trajectory evaluator against trajectories whose errors are worked out by hand.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <numbers>
#include <vector>

#include "embodied/eval/trajectory_metrics.h"

namespace ep::eval {
namespace {

constexpr double kPi = std::numbers::pi;

Eigen::Matrix4d pose(const Eigen::Vector3d& t, double yaw = 0) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  m.topRightCorner<3, 1>() = t;
  return m;
}

// A unit square in the xy plane, centred on the origin.
std::vector<Eigen::Matrix4d> square() {
  return {pose({-0.5, -0.5, 0}), pose({0.5, -0.5, 0}), pose({0.5, 0.5, 0}), pose({-0.5, 0.5, 0})};
}

// A rigid motion: 90 degrees about z, then a translation.
Eigen::Matrix4d motion() { return pose({1, 2, 3}, kPi / 2); }

TEST(TrajectoryMetrics, IdenticalTrajectoriesHaveNoError) {
  const auto gt = square();
  auto ate = absolute_trajectory_error(gt, gt);
  ASSERT_TRUE(ate.has_value()) << ate.status().message();
  EXPECT_NEAR(ate->rmse_m, 0, 1e-12);
  auto rpe = relative_pose_error(gt, gt);
  ASSERT_TRUE(rpe.has_value());
  EXPECT_EQ(rpe->pairs, 3u);
  EXPECT_NEAR(rpe->rmse_translation_m, 0, 1e-12);
  EXPECT_NEAR(rpe->rmse_rotation_deg, 0, 1e-6);
}

TEST(TrajectoryMetrics, AWholeTrajectoryMovedRigidlyHasNoError) {
  const auto gt = square();
  std::vector<Eigen::Matrix4d> est;
  for (const auto& g : gt) est.push_back(motion() * g);
  auto ate = absolute_trajectory_error(gt, est);
  ASSERT_TRUE(ate.has_value());
  EXPECT_NEAR(ate->rmse_m, 0, 1e-12);
  // The alignment found is the inverse motion.
  const Eigen::Matrix4d inv = motion().inverse();
  EXPECT_TRUE(ate->alignment.rotation.isApprox(inv.topLeftCorner<3, 3>(), 1e-12));
  EXPECT_TRUE(ate->alignment.translation.isApprox(inv.topRightCorner<3, 1>(), 1e-12));
  // Relative motions do not see a change of world.
  auto rpe = relative_pose_error(gt, est);
  ASSERT_TRUE(rpe.has_value());
  EXPECT_NEAR(rpe->max_translation_m, 0, 1e-12);
  EXPECT_NEAR(rpe->max_rotation_deg, 0, 1e-6);
}

// Corners lifted +d, -d, +d, -d out of the plane: the centroid and the best rotation do not
// change (the lifts are uncorrelated with the corners), so every corner stays d away: ATE = d.
TEST(TrajectoryMetrics, AteOfAlternatingLiftsIsTheLift) {
  const double d = 0.03;
  const auto gt = square();
  std::vector<Eigen::Matrix4d> est;
  for (size_t i = 0; i < gt.size(); ++i) {
    Eigen::Matrix4d e = gt[i];
    e(2, 3) += i % 2 ? -d : d;
    est.push_back(motion() * e);  // in another world: the alignment must take it back first
  }
  auto ate = absolute_trajectory_error(gt, est);
  ASSERT_TRUE(ate.has_value());
  EXPECT_NEAR(ate->rmse_m, d, 1e-12);
  EXPECT_NEAR(ate->mean_m, d, 1e-12);
  EXPECT_NEAR(ate->median_m, d, 1e-12);
  EXPECT_NEAR(ate->max_m, d, 1e-12);
}

// Ground truth steps 1 m along x; the estimate 1.1 m: every pair is 0.1 m off, no rotation.
TEST(TrajectoryMetrics, RpeOfAStretchedStepIsTheStretch) {
  std::vector<Eigen::Matrix4d> gt, est;
  for (int i = 0; i < 5; ++i) {
    gt.push_back(pose({double(i), 0, 0}));
    est.push_back(pose({1.1 * i, 0, 0}));
  }
  auto rpe = relative_pose_error(gt, est);
  ASSERT_TRUE(rpe.has_value());
  ASSERT_EQ(rpe->pairs, 4u);
  for (double t : rpe->translation_m) EXPECT_NEAR(t, 0.1, 1e-12);
  EXPECT_NEAR(rpe->median_translation_m, 0.1, 1e-12);
  EXPECT_NEAR(rpe->rmse_translation_m, 0.1, 1e-12);
  EXPECT_NEAR(rpe->max_rotation_deg, 0, 1e-6);
}

// The estimate turns theta more per step about z at the same positions. Pair i: the relative
// rotation is off by theta, and the step, seen from the estimate's frame i (yaw i theta), is
// R_z(-i theta) e_x against e_x: |R_z(-i theta) e_x - e_x| = 2 sin(i theta / 2).
TEST(TrajectoryMetrics, RpeOfAnExtraTurnPerStep) {
  const double theta = 2.0 * kPi / 180.0;
  std::vector<Eigen::Matrix4d> gt, est;
  for (int i = 0; i < 4; ++i) {
    gt.push_back(pose({double(i), 0, 0}));
    est.push_back(pose({double(i), 0, 0}, i * theta));
  }
  auto rpe = relative_pose_error(gt, est);
  ASSERT_TRUE(rpe.has_value());
  ASSERT_EQ(rpe->pairs, 3u);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_NEAR(rpe->rotation_deg[i], 2.0, 1e-9) << "pair " << i;
    EXPECT_NEAR(rpe->translation_m[i], 2.0 * std::sin(double(i) * theta / 2.0), 1e-12) << "pair " << i;
  }
  EXPECT_NEAR(rpe->median_rotation_deg, 2.0, 1e-9);
  EXPECT_NEAR(rpe->median_translation_m, 2.0 * std::sin(theta / 2.0), 1e-12);
}

TEST(TrajectoryMetrics, MatchesByNearestTimestampAndSkipsMissingFrames) {
  std::vector<TimedPose> gt, est;
  for (int i = 0; i < 6; ++i) gt.push_back({i / 30.0, pose({double(i), 0, 0})});
  // Frame 2 missing (refused), the others 5 ms late; one more far outside the ground truth.
  for (int i : {0, 1, 3, 4, 5}) est.push_back({i / 30.0 + 0.005, pose({double(i), 0, 0})});
  est.push_back({10.0, pose({0, 0, 0})});
  const auto m = match_by_timestamp(gt, est, 0.01);
  ASSERT_EQ(m.size(), 5u);
  const size_t want_gt[] = {0, 1, 3, 4, 5};
  for (size_t k = 0; k < m.size(); ++k) {
    EXPECT_EQ(m[k].first, want_gt[k]);
    EXPECT_EQ(m[k].second, k);
  }
  // A tighter tolerance than the lag matches nothing.
  EXPECT_TRUE(match_by_timestamp(gt, est, 0.004).empty());
}

TEST(TrajectoryMetrics, AngleBetweenDirections) {
  EXPECT_NEAR(*angle_between_deg({0, 0, 1}, {0, 1, 1}), 45.0, 1e-12);
  EXPECT_NEAR(*angle_between_deg({0, 0, 2}, {0, 0, -1}), 180.0, 1e-12);
  EXPECT_NEAR(*angle_between_deg({1, 0, 0}, {1, 1e-9, 0}), 1e-9 * 180.0 / kPi, 1e-18);  // small angles stay exact
  EXPECT_FALSE(angle_between_deg({0, 0, 0}, {0, 0, 1}).has_value());
  EXPECT_FALSE(angle_between_deg({NAN, 0, 0}, {0, 0, 1}).has_value());
}

TEST(TrajectoryMetrics, RefusesMismatchedOrEmptyInput) {
  const auto gt = square();
  const std::vector<Eigen::Matrix4d> shorter(gt.begin(), gt.begin() + 3);
  EXPECT_EQ(absolute_trajectory_error(gt, shorter).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(relative_pose_error(gt, shorter).status().code(), StatusCode::kInvalidArgument);
  EXPECT_FALSE(absolute_trajectory_error({}, {}).has_value());
  const std::vector<Eigen::Matrix4d> one(gt.begin(), gt.begin() + 1);
  EXPECT_FALSE(relative_pose_error(one, one).has_value());
  std::vector<Eigen::Matrix4d> bad = gt;
  bad[1](0, 3) = NAN;
  EXPECT_FALSE(absolute_trajectory_error(gt, bad).has_value());
  EXPECT_FALSE(relative_pose_error(gt, bad).has_value());
}

}  // namespace
}  // namespace ep::eval
