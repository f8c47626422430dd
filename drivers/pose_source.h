// PoseSource: camera-to-world poses that come separately from the frames (a trajectory file,
// the robot's odometry, a fixed mounting).
//
// Every pose is OpenCV camera -> raw world, validated by validate_pose() before use. A pose
// source is opened once (start-up allocations); pose_at() allocates nothing.
// Thread-safety: pose_at() from one thread (the capture thread); sources with their own reader
// thread synchronise internally.
#pragma once

#include <Eigen/Core>

#include <chrono>
#include <cstdint>
#include <string>

#include "embodied/core/status.h"
#include "embodied/drivers/frame.h"

namespace ep::drivers {

// Which body a trajectory describes.
enum class PoseConvention : uint8_t {
  kOptical,  // the camera itself, OpenCV axes (x right, y down, z forward): TUM ground truth
  kBody,     // a body frame x forward, y left, z up, camera rigidly mounted looking along x
             // (the EmbodiedScan demo): cam2global = [R(q) M | t], M = [[0,0,1],[-1,0,0],[0,-1,0]]
};

// The fixed rotation from OpenCV camera axes to the body frame above.
Eigen::Matrix3d body_to_optical_rotation();

struct PoseSample {
  Eigen::Matrix4d cam2global = Eigen::Matrix4d::Identity();
  PoseState state = PoseState::kMeasured;
};

class PoseSource {
 public:
  virtual ~PoseSource() = default;
  virtual Status open() = 0;
  // The pose for a frame, by its timestamp (seconds) and index. Waits at most `timeout` for a
  // live stream to reach `timestamp`. kNotFound: no pose covers this frame (outside the
  // trajectory); kInvalidArgument: the pose failed validation (message says why); kTimeout.
  virtual Expected<PoseSample> pose_at(double timestamp, uint64_t frame_index,
                                       std::chrono::milliseconds timeout) = 0;
  virtual const char* describe() const = 0;
};

// Applies a pose source to a frame: sets a validated pose, or marks it kRejected / kNone with
// the reason in frame.pose_status. Never fails the frame itself.
void apply_pose_source(PoseSource& poses, Frame& frame, std::chrono::milliseconds timeout);

}  // namespace ep::drivers
