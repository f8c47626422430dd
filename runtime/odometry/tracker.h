// Tracker: the camera's pose from its depth frames alone, on the device (frame-to-model RGB-D
// odometry, as KinectFusion does it, in fixed memory).
//
// Per frame: the depth pyramid with normals (ops/depth_pyramid); point-to-plane ICP, coarse
// to fine, of the frame against the model as seen from the last tracked camera, starting from
// the last frame's motion (constant velocity), each step's sums on the device
// (ops/icp_reduce) and its 6x6 solve on the host (icp_solver); the tracking checks
// (tracking_checks); then the frame is fused into the rolling TSDF volume (ops/tsdf_volume)
// and the model is raycast at the new pose for the next frame.
//
// A refused frame (tracking lost) changes no pose and no model: the next frame is tracked
// from the last tracked camera, with no velocity. After bounds.reset_after refusals in a row
// the model restarts from the current frame, placed at the last tracked pose (that frame's
// own pose is refused too: it is an assumption); tracking goes on from there.
//
// Poses are camera -> odometry world: the first frame's camera is the identity. Everything is
// allocated by create(); track() allocates nothing (host or Vulkan).
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <memory>

#include "embodied/core/status.h"
#include "embodied/odometry/depth_view.h"
#include "embodied/odometry/odometry_config.h"
#include "embodied/vk/context.h"
#include "embodied/vk/graph.h"
#include "embodied/vk/kernel_cache.h"

namespace ep::odometry {

enum class TrackState : uint8_t {
  kStarted,  // the first frame: the world's origin, the model begins
  kTracked,
  kLost,     // refused: see TrackResult::reason
  kReset,    // refused; the model restarts from this frame
};
const char* track_state_name(TrackState s);

struct TrackResult {
  TrackState state = TrackState::kLost;
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();  // camera -> odometry world (kStarted, kTracked)
  Status reason;                                       // why a frame was refused
  uint64_t inliers = 0, valid_pixels = 0;              // level 0
  double rms_m = 0;
  uint32_t iterations = 0;
  double prepare_ms = 0, icp_ms = 0, fuse_ms = 0;      // host wall time of the three parts
  double total_ms() const { return prepare_ms + icp_ms + fuse_ms; }
  bool has_pose() const { return state == TrackState::kStarted || state == TrackState::kTracked; }
};

struct TrackerCounters {
  uint64_t frames = 0, tracked = 0, lost = 0, resets = 0;
  uint64_t lost_claims = 0;  // TSDF blocks that could not take their slot (the view wider than the volume)
};

class Tracker {
 public:
  static Expected<std::unique_ptr<Tracker>> create(vk::Context& ctx, vk::KernelCache& kernels, const OdometryConfig& c);
  ~Tracker();

  // kInvalidArgument for a depth image that cannot be read (too large, bad intrinsics): nothing
  // changes. Otherwise a result, refused or not; device errors are returned as they come.
  Expected<TrackResult> track(const DepthView& depth);

  const TrackerCounters& counters() const { return counters_; }
  const OdometryConfig& config() const { return config_; }
  const vk::Footprint& device_footprint() const;
  // The last tracked camera's model depth (level 0), for tests: copied into `out` (frame size).
  Status read_model_depth(float* out, uint64_t floats) const;

 private:
  struct Impl;
  explicit Tracker(const OdometryConfig& c);
  Status upload(const DepthView& d);
  Status fuse(const Eigen::Matrix4d& pose);
  Status restart_model(const Eigen::Matrix4d& pose);

  OdometryConfig config_;
  std::unique_ptr<Impl> impl_;
  TrackerCounters counters_;
  Eigen::Matrix4d model_pose_ = Eigen::Matrix4d::Identity();  // the camera the model was raycast from
  Eigen::Matrix4d velocity_ = Eigen::Matrix4d::Identity();    // the last tracked step
  bool has_model_ = false;
  uint32_t lost_streak_ = 0;
  uint32_t frame_id_ = 0;  // TSDF claims
  uint32_t width_ = 0, height_ = 0;
};

}  // namespace ep::odometry
