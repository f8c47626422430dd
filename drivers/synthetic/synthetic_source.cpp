#include "embodied/drivers/synthetic/synthetic_source.h"

#include <Eigen/Geometry>
#include <thread>

#include "embodied/drivers/synthetic/room_scene.h"

namespace ep::drivers {

SyntheticSource::SyntheticSource(std::string uri, SyntheticOptions options) : options_(options) {
  info_.uri = std::move(uri);
  info_.kind = "synthetic";
  info_.scene_name = options_.rooms ? "synthetic-walk" : "synthetic-room";
  // The scene is built here, not per frame (frames allocate nothing).
  scene_ = options_.rooms ? synthetic::walk_scene(options_.rooms) : synthetic::default_room();
}

Eigen::Matrix4d SyntheticSource::axis_align_matrix() {
  // Raw world = the room turned by 25 degrees and moved; A maps it back (floor at z = 0).
  Eigen::Matrix4d a = Eigen::Matrix4d::Identity();
  a.topLeftCorner<3, 3>() = Eigen::AngleAxisd(25.0 * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  a.topRightCorner<3, 1>() = Eigen::Vector3d(0.4, -0.3, 1.1);
  return a;
}

Eigen::Matrix4d SyntheticSource::intrinsics() const {
  // 525 px focal length at 640x480, scaled with the image width.
  const double f = 525.0 * options_.width / 640.0;
  return pinhole(f, f, (options_.width - 1) / 2.0, (options_.height - 1) / 2.0);
}

Status SyntheticSource::open(const FrameCapacities& limits) {
  if (options_.width < 8 || options_.height < 8 || options_.width > 4096 || options_.height > 4096)
    return Status::error(StatusCode::kInvalidArgument, "%s: image size %ux%u outside 8..4096", info_.uri.c_str(),
                         options_.width, options_.height);
  if (options_.live && !(options_.fps > 0 && options_.fps <= 1000))
    return Status::error(StatusCode::kInvalidArgument, "%s: fps %g outside (0, 1000]", info_.uri.c_str(), options_.fps);
  if (options_.width > limits.colour_width || options_.height > limits.colour_height ||
      options_.width > limits.depth_width || options_.height > limits.depth_height)
    return Status::error(StatusCode::kCapacityExceeded, "%s: frames are %ux%u, the capacities %ux%u (colour) %ux%u (depth)",
                         info_.uri.c_str(), options_.width, options_.height, limits.colour_width, limits.colour_height,
                         limits.depth_width, limits.depth_height);
  info_.colour_width = info_.depth_width = options_.width;
  info_.colour_height = info_.depth_height = options_.height;
  info_.depth_shift = 1000.f;
  info_.frame_count = int64_t(options_.frames);
  info_.live = options_.live;
  info_.provides_pose = true;
  start_ = std::chrono::steady_clock::now();
  opened_ = true;
  return Status::ok();
}

Status SyntheticSource::next(Frame& frame, std::chrono::milliseconds timeout) {
  if (!opened_) return Status::error(StatusCode::kFailedPrecondition, "%s: next() before open()", info_.uri.c_str());
  if (cursor_ >= options_.frames)
    return Status::error(StatusCode::kUnavailable, "%s: end of the sequence after %llu frames", info_.uri.c_str(),
                         (unsigned long long)options_.frames);
  if (options_.live) {
    const auto due = start_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                  std::chrono::duration<double>(double(cursor_) / options_.fps));
    const auto now = std::chrono::steady_clock::now();
    if (due > now + timeout) {
      std::this_thread::sleep_for(timeout);
      return Status::error(StatusCode::kTimeout, "%s: no frame within %lld ms", info_.uri.c_str(),
                           (long long)timeout.count());
    }
    std::this_thread::sleep_until(due);
  }
  const uint64_t i = cursor_++;
  EP_RETURN_IF_ERROR(frame.set_colour_size(options_.width, options_.height));
  EP_RETURN_IF_ERROR(frame.set_depth_size(options_.width, options_.height));
  const Eigen::Matrix4d k = intrinsics();
  const bool walk = options_.rooms > 0;
  const Eigen::Matrix4d t_aligned = walk ? synthetic::walk_pose(i, options_.frames, options_.rooms)
                                         : synthetic::camera_path_pose(i, options_.frames);
  synthetic::render_view(scene_, t_aligned, k(0, 0), k(1, 1), k(0, 2), k(1, 2),
                         options_.width, options_.height, 1000.f, frame.colour(), frame.depth());
  frame.index = i;
  frame.timestamp = double(i) / options_.fps;
  frame.depth_shift = 1000.f;
  frame.cam2img = k;
  frame.depth_cam2img = k;
  frame.axis_align = axis_align_matrix();
  frame.has_points = false;
  frame.point_count = 0;
  frame.set_pose(axis_align_matrix().inverse() * t_aligned, PoseState::kMeasured);
  return Status::ok();
}

}  // namespace ep::drivers
