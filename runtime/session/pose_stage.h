// The poses and the world of a run, between capture and the pipeline: each frame passes here
// before it becomes a pipeline's input.
//
//   odometry   (--poses odometry) the frame's pose comes from its own depth (odometry/tracker.h),
//              whatever the source said: kEstimated, or kRejected with the tracker's reason
//              (tracking lost) so that the pipeline refuses the frame and the loop goes on.
//   up         (--up auto) the up direction from the first frame with a pose whose depth shows a
//              horizontal plane (odometry/up_estimate.h) fixes the axis alignment of the run:
//              z up, floor at z = 0 (its heights' 1st percentile), x and y centred on that camera
//              (drivers/align/axis_alignment.h's rule). Frames before it are refused, saying why.
//              With odometry an explicit up vector (--up -y, ...) or matrix (--axis-align) is in
//              the first camera's axes, the odometry's world.
//   trajectory (--trajectory-out FILE) the pose each answer used, camera to the answers' world
//              (A T), one TUM line per frame; a frame without one is a comment naming why.
//
// world.up_in_first_camera: the up direction of the answers' world seen from the first camera
// with a pose, for every run (from --up auto, or implied by the source's alignment).
// Everything is allocated at create(); apply() and used() allocate nothing.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/drivers/frame.h"
#include "embodied/drivers/frame_source.h"
#include "embodied/drivers/pose/trajectory_writer.h"
#include "embodied/odometry/tracker.h"
#include "embodied/odometry/up_estimate.h"
#include "embodied/vk/context.h"
#include "embodied/vk/kernel_cache.h"

namespace ep::session {

struct PoseStageOptions {
  bool odometry = false;
  enum class Up : uint8_t { kSource, kAuto, kVector, kMatrix } up = Up::kSource;
  Eigen::Vector3d up_vector = Eigen::Vector3d(0, -1, 0);      // kVector: in the first camera's axes
  Eigen::Matrix4d axis_align = Eigen::Matrix4d::Identity();   // kMatrix
  std::string trajectory_out;
  odometry::OdometryConfig odometry_config;                   // capacities set from the source
  odometry::UpEstimateOptions up_options;
};

// How the run's world was fixed, once it is.
struct WorldFix {
  uint64_t frame = 0;                                        // the frame that fixed it
  Eigen::Vector3d up_in_first_camera = Eigen::Vector3d::UnitZ();
  Eigen::Matrix4d axis_align = Eigen::Matrix4d::Identity();
  odometry::UpEstimate estimate;                             // --up auto: the planes it rests on
  bool estimated = false;
};

struct PoseStageCounters {
  uint64_t odometry_lost = 0, odometry_resets = 0;
  uint64_t waiting_for_up = 0;  // frames refused before the world was fixed
};

class PoseStage {
 public:
  static Expected<std::unique_ptr<PoseStage>> create(vk::Context& ctx, vk::KernelCache& kernels,
                                                     const PoseStageOptions& options, const drivers::SourceInfo& info);

  // Sets the frame's pose and axis alignment (see above). A refusal is a pose state, not an
  // error; errors are the device's or the trajectory file's.
  Status apply(drivers::Frame& f);
  // After the pipeline took (`used`) or refused the frame: its trajectory line.
  Status used(const drivers::Frame& f, bool used, const char* refusal);

  // The world, once fixed; nullptr before. `fixed_now()`: fixed by the last apply().
  const WorldFix* world() const { return world_ ? &*world_ : nullptr; }
  bool fixed_now() const { return fixed_now_; }
  // The answers' "world" member, {"up_in_first_camera":[x,y,z]}; empty before the world is fixed.
  std::string_view world_json() const { return world_json_; }
  double last_odometry_ms() const { return last_ms_; }
  bool odometry() const { return tracker_ != nullptr; }
  const odometry::TrackResult& last_track() const { return last_track_; }
  const PoseStageCounters& counters() const { return counters_; }
  const odometry::Tracker* tracker() const { return tracker_.get(); }
  uint64_t device_bytes() const;

 private:
  PoseStage() = default;
  Status fix_world(drivers::Frame& f);
  void set_world(uint64_t frame, const Eigen::Matrix4d& first_pose, const Eigen::Matrix4d& axis_align,
                 const odometry::UpEstimate* estimate);

  PoseStageOptions options_;
  std::unique_ptr<odometry::Tracker> tracker_;
  std::optional<odometry::UpEstimator> up_;
  drivers::TrajectoryWriter trajectory_;
  std::optional<WorldFix> world_;
  bool fixed_ = false, fixed_now_ = false;
  std::vector<double> heights_;
  char world_json_buf_[160] = {};
  std::string_view world_json_;
  odometry::TrackResult last_track_;
  double last_ms_ = 0;
  PoseStageCounters counters_;
};

}  // namespace ep::session
