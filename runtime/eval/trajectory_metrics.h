// Trajectory accuracy, as the TUM RGB-D benchmark defines it, for camera-to-world poses:
//
//   ATE  absolute trajectory error: the estimate's positions are first moved onto the ground
//        truth's by the rigid motion (rotation and translation, no scale) that minimises the sum
//        of squared distances (Horn 1987, in Umeyama's SVD form); the ATE is the RMSE of the
//        distances left.
//   RPE  relative pose error between consecutive poses i, i+1 of the matched list:
//        E_i = (G_i^-1 G_i+1)^-1 (P_i^-1 P_i+1); its translation length and rotation angle.
//
// Poses are matched by timestamp first (match_by_timestamp), so an estimate with missing frames
// (refused by the odometry) is compared on the frames it has; an RPE pair then spans the gap.
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <span>
#include <utility>
#include <vector>

#include "embodied/core/status.h"

namespace ep::eval {

struct TimedPose {
  double timestamp = 0;
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();  // camera to world
};

// Pairs (ground-truth index, estimate index), in the estimate's order: each estimate takes the
// ground-truth pose nearest in time within max_diff_s, each ground-truth pose used once.
// Both lists must be sorted by time.
std::vector<std::pair<size_t, size_t>> match_by_timestamp(std::span<const TimedPose> ground_truth,
                                                          std::span<const TimedPose> estimate, double max_diff_s);

// x_gt ~ rotation * x_est + translation.
struct RigidAlignment {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
};

// The least-squares rigid motion taking `estimate` onto `ground_truth` (same length, >= 3
// points not all on one line for a unique rotation; kInvalidArgument for fewer than 1).
Expected<RigidAlignment> align_rigid(std::span<const Eigen::Vector3d> ground_truth,
                                     std::span<const Eigen::Vector3d> estimate);

struct AteResult {
  size_t poses = 0;
  double rmse_m = 0, mean_m = 0, median_m = 0, max_m = 0;
  RigidAlignment alignment;
};

// Over matched poses: ground_truth[i] against estimate[i].
Expected<AteResult> absolute_trajectory_error(std::span<const Eigen::Matrix4d> ground_truth,
                                              std::span<const Eigen::Matrix4d> estimate);

struct RpeResult {
  size_t pairs = 0;
  std::vector<double> translation_m, rotation_deg;  // per pair i, i+1
  double median_translation_m = 0, median_rotation_deg = 0;
  double rmse_translation_m = 0, rmse_rotation_deg = 0;
  double max_translation_m = 0, max_rotation_deg = 0;
};

// Over matched poses, consecutive pairs (at least 2 poses).
Expected<RpeResult> relative_pose_error(std::span<const Eigen::Matrix4d> ground_truth,
                                        std::span<const Eigen::Matrix4d> estimate);

// The rotation angle of R in degrees, in [0, 180] (clamped acos of (trace - 1) / 2).
double rotation_angle_deg(const Eigen::Matrix3d& r);

// The angle between two directions in degrees, in [0, 180]; kInvalidArgument for a zero or
// non-finite vector.
Expected<double> angle_between_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b);

}  // namespace ep::eval
