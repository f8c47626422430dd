// Every capacity and threshold of the odometry, fixed at start-up. The defaults are
// KinectFusion's choices where it made one (a 3-level pyramid with 10, 5, 4 iterations, 10 cm
// and about 37 degrees association gates, a bilateral filter on the depth that is tracked),
// measured on 7-Scenes (docs/odometry.md) where it did not.
#pragma once

#include <array>
#include <cstdint>

#include "embodied/core/status.h"
#include "embodied/ops/depth_pyramid.h"
#include "embodied/ops/tsdf_volume.h"

namespace ep::odometry {

// When a frame's pose is refused as lost (see Tracker::track).
struct TrackingBounds {
  double min_inlier_fraction = 0.3;  // of the frame's valid pixels, at level 0
  uint32_t min_inliers = 2000;
  double max_rms_m = 0.02;           // point-to-plane residual of the inliers
  double max_step_m = 0.3;           // camera motion from the last tracked frame, per frame since
  double max_step_deg = 30;
  uint32_t reset_after = 5;          // consecutive lost frames before the model restarts
};

struct OdometryConfig {
  uint32_t max_width = 640, max_height = 480;
  uint32_t levels = 3;
  std::array<uint32_t, ops::kMaxDepthLevels> iterations = {4, 5, 10, 10};  // level 0 (finest) first; 0 skips a level
  double min_depth_m = 0.2, max_depth_m = 4.0;  // tracked depth; the model holds no more than integrate_max_depth_m
  uint32_t bilateral_radius = 2;
  double sigma_space_px = 2.0, sigma_depth_m = 0.03;
  double max_distance_m = 0.1, min_normal_cos = 0.8, huber_m = 0.01;
  double converged_rad = 1e-5, converged_m = 1e-5;  // an increment this small ends a level
  // The model: raycast at this pyramid level (0: full resolution); finer source levels are
  // associated with it.
  uint32_t model_level = 0;
  uint32_t blocks_per_axis = 32;  // 32 blocks of 8 voxels of 2 cm: 5.12 m across, 64 MiB
  double voxel_m = 0.02, trunc_m = 0.06;
  double integrate_max_depth_m = 4.0;  // under the volume's span: one frame's blocks never share a slot
  uint32_t max_weight = 64;
  uint32_t mark_stride = 2, raycast_samples = 4;
  TrackingBounds bounds;

  ops::DepthPyramidConfig pyramid() const { return {max_width, max_height, levels, bilateral_radius}; }
  ops::TsdfConfig tsdf() const { return {blocks_per_axis, voxel_m, mark_stride, raycast_samples}; }
};

Status check_odometry_config(const OdometryConfig& c);

}  // namespace ep::odometry
