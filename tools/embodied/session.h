// The session `embodied run` and `embodied bench` open before their loop, set up in one place:
// the frame source (with the alignment and the frame budget asked for), the pose source, the
// Vulkan context and kernels, the pose stage (--poses odometry, --up auto, --trajectory-out:
// session/pose_stage.h), the detector's capacities fitted to the source, and the queue between
// the capture thread and the loop.
#pragma once

#include <algorithm>
#include <cstdint>
#include <memory>
#include <span>

#include "embodied/core/status.h"
#include "embodied/drivers/capture/frame_queue.h"
#include "embodied/drivers/frame_source.h"
#include "embodied/drivers/pose_source.h"
#include "embodied/drivers/source_factory.h"
#include "embodied/perception/detector.h"
#include "embodied/session/pose_stage.h"
#include "embodied/vk/context.h"
#include "embodied/vk/kernel_cache.h"
#include "tools/embodied/session_options.h"

namespace ep::cli {

struct SessionRequest {
  const char* command = "run";  // names the command in the notes said once on stderr
  SourceArgs source;
  PipelineArgs pipeline;
  int64_t source_frames = -1;      // recordings play at most this many; the synthetic room is this long
  uint32_t points_per_frame = 0;   // the detector's per-view point budget; 0 = its default
  bool drop_when_live = true;      // a live camera's oldest frame is dropped when the loop is slower
  // Boxes a detector answer keeps (the best; the rest counted), as run's --max-boxes: the host
  // arena holds this many, not every class of every candidate (~1.1 M boxes, 104 MiB).
  uint32_t max_boxes = 100000;
  TrajectoryArgs trajectory;       // the pose stage's --trajectory-out
};

struct Session {
  std::unique_ptr<drivers::FrameSource> source;
  std::unique_ptr<drivers::PoseSource> poses;  // null: the source's own poses
  std::unique_ptr<vk::Context> ctx;
  std::unique_ptr<vk::KernelCache> kernels;
  perception::DetectorCapacities capacities;  // for the detector and the grounder
  std::unique_ptr<drivers::FrameQueue> queue;
  std::unique_ptr<session::PoseStage> pose_stage;  // odometry, --up auto, the trajectory, the world

  const drivers::SourceInfo& info() const { return source->info(); }
  // The source's whole-scene points (a manifest's "points"): multi-view mode's network input,
  // exactly as given (docs/scene-manifest.md); empty when none.
  std::span<const float> scene_points() const { return source->scene_points(); }
  // Whether the pipeline's frames bring their points, so that no depth is unprojected: the
  // views' given points, or in multi-view mode the scene's.
  bool given_points(bool multiview) const {
    return info().max_points > 0 || (multiview && !scene_points().empty());
  }
};

// Everything opened; an error says which part failed ("opening the source: ...").
Expected<Session> open_session(const SessionRequest& request);

// The driver options of SourceArgs (the alignment the source applies itself: none with
// --poses odometry or --up auto, whose alignment the pose stage makes) with a frame budget (-1:
// none); for other readers of the same frames (the bench's reference and its recompute emulation).
Expected<drivers::SourceOptions> source_options(const SourceArgs& args, int64_t frames);

// A pipeline's image, depth and point capacities from what the source delivers (detector,
// grounder and occupancy capacities share these fields).
template <class Capacities>
void fit_to_source(Capacities& cap, const drivers::SourceInfo& info) {
  cap.image_width = std::max(info.colour_width, 1u);
  cap.image_height = std::max(info.colour_height, 1u);
  cap.depth_width = std::max(info.depth_width, 1u);
  cap.depth_height = std::max(info.depth_height, 1u);
  if (info.max_points) cap.points_per_frame = std::max(cap.points_per_frame, info.max_points);
}

}  // namespace ep::cli
