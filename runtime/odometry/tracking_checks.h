// Whether a converged ICP result is a pose to use: the tracking-loss rules, apart from the
// device so they can be tested on their own. A refusal says which bound was passed and by how
// much.
#pragma once

#include <Eigen/Core>

#include <cstdint>

#include "embodied/core/status.h"
#include "embodied/odometry/odometry_config.h"

namespace ep::odometry {

struct IcpOutcome {
  uint64_t inliers = 0, valid_source = 0;  // at level 0
  double rms_m = 0;
  Eigen::Matrix4d step = Eigen::Matrix4d::Identity();  // the camera's motion from the model's camera
  uint32_t frames_since_tracked = 1;                   // 1 when the previous frame was tracked
};

// kOk, or kOutOfRange naming the rule: too few valid pixels or inliers, a residual past the
// bound, a step past the bound (the step bounds scale with frames_since_tracked).
Status check_tracking(const TrackingBounds& b, const IcpOutcome& o);

}  // namespace ep::odometry
