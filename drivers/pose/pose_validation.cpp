#include "embodied/drivers/pose/pose_validation.h"

#include <Eigen/Dense>
#include <cmath>

namespace ep::drivers {

Status validate_pose(const Eigen::Matrix4d& pose, const char* what) {
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c)
      if (!std::isfinite(pose(r, c)))
        return Status::error(StatusCode::kInvalidArgument, "%s: element (%d,%d) is not finite", what, r, c);
  const double last[4] = {0, 0, 0, 1};
  for (int c = 0; c < 4; ++c)
    if (std::abs(pose(3, c) - last[c]) > kPoseRigidTolerance)
      return Status::error(StatusCode::kInvalidArgument, "%s: last row is not [0 0 0 1] (element %d = %g)",
                           what, c, pose(3, c));
  const Eigen::Matrix3d r = pose.topLeftCorner<3, 3>();
  const double ortho = (r * r.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (ortho > kPoseRigidTolerance)
    return Status::error(StatusCode::kInvalidArgument, "%s: rotation is not orthonormal (max |R R^T - I| = %.3g > %g)",
                         what, ortho, kPoseRigidTolerance);
  const double det = r.determinant();
  if (std::abs(det - 1.0) > kPoseRigidTolerance)
    return Status::error(StatusCode::kInvalidArgument, "%s: rotation determinant is %.4f, not +1", what, det);
  return Status::ok();
}

}  // namespace ep::drivers
