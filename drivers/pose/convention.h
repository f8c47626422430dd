// Turns a trajectory sample into an OpenCV camera-to-world pose under a PoseConvention.
#pragma once

#include <Eigen/Core>

#include "embodied/drivers/pose_source.h"

namespace ep::drivers {

inline Eigen::Matrix4d to_camera_pose(const Eigen::Matrix4d& sample, PoseConvention convention) {
  if (convention == PoseConvention::kOptical) return sample;
  Eigen::Matrix4d m = sample;
  m.topLeftCorner<3, 3>() = sample.topLeftCorner<3, 3>() * body_to_optical_rotation();
  return m;
}

}  // namespace ep::drivers
