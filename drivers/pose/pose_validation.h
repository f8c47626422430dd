// Validation of camera-to-world poses: every pose that enters a frame passes here.
#pragma once

#include <Eigen/Core>

#include "embodied/core/status.h"

namespace ep::drivers {

// Tolerances of validate_pose(): |R R^T - I| and |det R - 1| element-wise, and the last row.
inline constexpr double kPoseRigidTolerance = 1e-3;

// Finite, last row [0 0 0 1], R R^T = I and det R = +1 within kPoseRigidTolerance.
// `what` names the pose in the message (e.g. "frame 12 pose").
Status validate_pose(const Eigen::Matrix4d& pose, const char* what);

}  // namespace ep::drivers
