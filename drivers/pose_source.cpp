#include "embodied/drivers/pose_source.h"

#include "embodied/drivers/pose/pose_validation.h"

namespace ep::drivers {

Eigen::Matrix3d body_to_optical_rotation() {
  Eigen::Matrix3d m;
  m << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  return m;
}

void apply_pose_source(PoseSource& poses, Frame& frame, std::chrono::milliseconds timeout) {
  Expected<PoseSample> p = poses.pose_at(frame.timestamp, frame.index, timeout);
  if (!p.has_value()) {
    frame.cam2global = Eigen::Matrix4d::Identity();
    frame.pose = p.status().code() == StatusCode::kInvalidArgument ? PoseState::kRejected : PoseState::kNone;
    frame.pose_status = p.status().with_context("frame %llu pose from %s", (unsigned long long)frame.index,
                                                poses.describe());
    return;
  }
  frame.set_pose(p->cam2global, p->state);
}

}  // namespace ep::drivers
