// Frame: one RGB-D observation in buffers that belong to the frame and are sized once.
//
// A Frame is allocated at start-up from FrameCapacities and reused for every frame after that:
// sources fill it in place (FrameSource::next) and never grow it. Colour is 8-bit BGR, depth is
// 16-bit in `depth_shift` units per metre (0 = no measurement).
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>

#include "embodied/core/status.h"

namespace ep::drivers {

struct FrameCapacities {
  uint32_t colour_width = 640;
  uint32_t colour_height = 480;
  uint32_t depth_width = 640;
  uint32_t depth_height = 480;
  uint32_t max_points = 0;  // rows of given points a frame can carry (manifest views[i].points)
};

// How far a frame's camera-to-world pose can be trusted.
enum class PoseState : uint8_t {
  kNone = 0,   // the source has no pose for this frame
  kMeasured,   // from a recording, a trajectory file or the robot
  kEstimated,  // from an odometry (less trustworthy)
  kRejected,   // a pose was given but failed validation; see Frame::pose_status
};
const char* pose_state_name(PoseState s);

class Frame {
 public:
  Frame() = default;
  Frame(Frame&&) noexcept = default;
  Frame& operator=(Frame&&) noexcept = default;

  // The one allocation of this frame's buffers.
  static Expected<Frame> allocate(const FrameCapacities& caps);
  const FrameCapacities& capacities() const { return caps_; }

  // Sets the image sizes of this frame; fails (kCapacityExceeded) beyond the capacities.
  Status set_colour_size(uint32_t width, uint32_t height);
  Status set_depth_size(uint32_t width, uint32_t height);
  Status set_point_count(uint32_t rows);

  // Row-major, tightly packed: colour width*3 bytes per row, depth width uint16 per row.
  uint8_t* colour() { return colour_.get(); }
  const uint8_t* colour() const { return colour_.get(); }
  uint16_t* depth() { return depth_.get(); }
  const uint16_t* depth() const { return depth_.get(); }
  // Given points (x, y, z rows) in the axis-aligned frame; empty unless has_points.
  std::span<float> points() { return {points_.get(), size_t(point_count) * 3}; }
  std::span<const float> points() const { return {points_.get(), size_t(point_count) * 3}; }

  uint32_t colour_width = 0, colour_height = 0;  // 0 x 0: no colour in this frame
  uint32_t depth_width = 0, depth_height = 0;    // 0 x 0: no depth in this frame
  uint32_t point_count = 0;
  bool has_points = false;        // true: the pipeline must use exactly points()
  float depth_shift = 1000.f;     // depth units per metre
  Eigen::Matrix4d cam2img = Eigen::Matrix4d::Identity();        // colour intrinsics (4x4)
  Eigen::Matrix4d depth_cam2img = Eigen::Matrix4d::Identity();  // depth intrinsics (4x4)
  Eigen::Matrix4d cam2global = Eigen::Matrix4d::Identity();     // camera -> raw world (OpenCV axes)
  PoseState pose = PoseState::kNone;
  Status pose_status;                                           // why a pose was rejected
  Eigen::Matrix4d axis_align = Eigen::Matrix4d::Identity();     // raw world -> axis-aligned world
  double timestamp = 0;   // seconds (device clock for cameras, the recording's for files)
  bool has_timestamp = true;  // false: the recording has none; timestamp is index / 30 Hz
  uint64_t index = 0;     // 0-based position in the source's sequence

  bool has_colour() const { return colour_width && colour_height; }
  bool has_depth() const { return depth_width && depth_height; }
  bool has_pose() const { return pose == PoseState::kMeasured || pose == PoseState::kEstimated; }

  // Sets the pose after validate_pose(); a bad pose leaves kRejected and the reason.
  void set_pose(const Eigen::Matrix4d& cam2global_pose, PoseState state);
  void clear_pose();

 private:
  FrameCapacities caps_;
  std::unique_ptr<uint8_t[]> colour_;
  std::unique_ptr<uint16_t[]> depth_;
  std::unique_ptr<float[]> points_;
};

// Pads a 3x3 intrinsic matrix to 4x4 (the EmbodiedScan convention).
Eigen::Matrix4d pad_intrinsics(const Eigen::Matrix3d& k);
Eigen::Matrix4d pinhole(double fx, double fy, double cx, double cy);

}  // namespace ep::drivers
