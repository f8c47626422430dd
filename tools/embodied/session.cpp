#include "tools/embodied/session.h"

#include <cstdio>


namespace ep::cli {
namespace {

// `--poses` when given (opened); for a source with no poses of its own (a camera) and no
// --poses, a fixed identity pose, said once on stderr: the camera is taken as fixed at the world
// origin. Otherwise none (the source's own poses).
Expected<std::unique_ptr<drivers::PoseSource>> open_pose_source(const std::string& poses, const drivers::SourceInfo& info,
                                                                const char* command) {
  std::string uri = poses;
  if (uri.empty()) {
    if (info.provides_pose) return std::unique_ptr<drivers::PoseSource>();
    std::fprintf(stderr,
                 "embodied %s: %s gives no camera poses and no --poses was given: the camera is taken as fixed at "
                 "the world origin (give --poses for a moving camera)\n",
                 command, info.uri.c_str());
    uri = "fixed:";
  }
  EP_ASSIGN_OR_RETURN(std::unique_ptr<drivers::PoseSource> p, drivers::make_pose_source(uri));
  if (Status s = p->open(); !s.is_ok()) return s.with_context("opening the pose source");
  return p;
}

}  // namespace

Expected<drivers::SourceOptions> source_options(const SourceArgs& args, int64_t frames) {
  drivers::SourceOptions so;
  so.max_frames = frames;
  if (!args.axis_align.empty()) {
    auto a = drivers::parse_axis_align_option(args.axis_align);
    if (!a) return a.status().with_context("--axis-align");
    so.axis_align = *a;
  } else if (!args.up.empty()) {
    auto a = drivers::parse_up_option(args.up);
    if (!a) return a.status().with_context("--up");
    so.axis_align = *a;
  }
  return so;
}

Expected<Session> open_session(const SessionRequest& r) {
  Session s;
  EP_ASSIGN_OR_RETURN(const drivers::SourceOptions so, source_options(r.source, r.source_frames));
  auto source = drivers::make_frame_source(r.source.uri, so);
  if (!source) return source.status().with_context("source");
  s.source = std::move(source).value();
  if (Status st = s.source->open(drivers::FrameCapacities{1920, 1080, 1920, 1080, 200000}); !st.is_ok()) {
    return st.with_context("opening the source");
  }
  const drivers::SourceInfo& info = s.source->info();
  auto poses = open_pose_source(r.source.poses, info, r.command);
  if (!poses) return poses.status().with_context("--poses");
  s.poses = std::move(poses).value();

  auto ctx = vk::Context::create(vk::options_from_environment());
  if (!ctx) return ctx.status().with_context("Vulkan");
  s.ctx = std::move(ctx).value();
  auto kernels = vk::KernelCache::create(*s.ctx);
  if (!kernels) return kernels.status().with_context("Vulkan");
  s.kernels = std::move(kernels).value();

  perception::DetectorCapacities& cap = s.capacities;
  cap.window_views = r.pipeline.window;
  if (r.points_per_frame) cap.points_per_frame = r.points_per_frame;
  fit_to_source(cap, info);
  if (r.pipeline.voxels) cap.voxels = r.pipeline.voxels;
  else if (r.pipeline.multiview()) cap.voxels = cap.scene_points;

  const drivers::QueuePolicy policy =
      info.live && r.drop_when_live ? drivers::QueuePolicy::kDropOldest : drivers::QueuePolicy::kWait;
  auto queue = drivers::FrameQueue::create(4, info.capacities(), policy);
  if (!queue) return queue.status().with_context("queue");
  s.queue = std::move(queue).value();
  return s;
}

}  // namespace ep::cli
