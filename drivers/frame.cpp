#include "embodied/drivers/frame.h"

#include <cstdio>
#include <new>

#include "embodied/drivers/pose/pose_validation.h"

namespace ep::drivers {

const char* pose_state_name(PoseState s) {
  switch (s) {
    case PoseState::kNone: return "none";
    case PoseState::kMeasured: return "measured";
    case PoseState::kEstimated: return "estimated";
    case PoseState::kRejected: return "rejected";
  }
  return "?";
}

Expected<Frame> Frame::allocate(const FrameCapacities& caps) {
  Frame f;
  f.caps_ = caps;
  const size_t colour_bytes = size_t(caps.colour_width) * caps.colour_height * 3;
  const size_t depth_pixels = size_t(caps.depth_width) * caps.depth_height;
  f.colour_.reset(new (std::nothrow) uint8_t[colour_bytes ? colour_bytes : 1]());
  f.depth_.reset(new (std::nothrow) uint16_t[depth_pixels ? depth_pixels : 1]());
  f.points_.reset(new (std::nothrow) float[caps.max_points ? size_t(caps.max_points) * 3 : 1]());
  if (!f.colour_ || !f.depth_ || !f.points_)
    return Status::error(StatusCode::kOutOfMemory, "frame buffers: %zu colour bytes, %zu depth pixels, %u points",
                         colour_bytes, depth_pixels, caps.max_points);
  return f;
}

Status Frame::set_colour_size(uint32_t width, uint32_t height) {
  if (width > caps_.colour_width || height > caps_.colour_height || uint64_t(width) * height >
      uint64_t(caps_.colour_width) * caps_.colour_height)
    return Status::error(StatusCode::kCapacityExceeded, "colour %ux%u exceeds the frame capacity %ux%u", width,
                         height, caps_.colour_width, caps_.colour_height);
  colour_width = width;
  colour_height = height;
  return Status::ok();
}

Status Frame::set_depth_size(uint32_t width, uint32_t height) {
  if (width > caps_.depth_width || height > caps_.depth_height)
    return Status::error(StatusCode::kCapacityExceeded, "depth %ux%u exceeds the frame capacity %ux%u", width, height,
                         caps_.depth_width, caps_.depth_height);
  depth_width = width;
  depth_height = height;
  return Status::ok();
}

Status Frame::set_point_count(uint32_t rows) {
  if (rows > caps_.max_points)
    return Status::error(StatusCode::kCapacityExceeded, "%u given points exceed the frame capacity of %u", rows,
                         caps_.max_points);
  point_count = rows;
  return Status::ok();
}

void Frame::set_pose(const Eigen::Matrix4d& cam2global_pose, PoseState state) {
  char what[48];
  std::snprintf(what, sizeof what, "frame %llu pose", static_cast<unsigned long long>(index));
  pose_status = validate_pose(cam2global_pose, what);
  if (pose_status.is_ok()) {
    cam2global = cam2global_pose;
    pose = state;
  } else {
    cam2global = Eigen::Matrix4d::Identity();
    pose = PoseState::kRejected;
  }
}

void Frame::clear_pose() {
  cam2global = Eigen::Matrix4d::Identity();
  pose = PoseState::kNone;
  pose_status = Status::ok();
}

Eigen::Matrix4d pad_intrinsics(const Eigen::Matrix3d& k) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = k;
  return m;
}

Eigen::Matrix4d pinhole(double fx, double fy, double cx, double cy) {
  Eigen::Matrix3d k;
  k << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return pad_intrinsics(k);
}

}  // namespace ep::drivers
