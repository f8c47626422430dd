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
  if (uri == "odometry") return std::unique_ptr<drivers::PoseSource>();  // the pose stage's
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

// The pose stage's options from --poses, --up and --axis-align, and the alignment the source
// applies itself (`so`): none with odometry or --up auto, whose world the pose stage fixes.
Status pose_stage_options(const SourceArgs& args, session::PoseStageOptions* stage, drivers::SourceOptions* so) {
  using Up = session::PoseStageOptions::Up;
  stage->odometry = args.poses == "odometry";
  if (args.up == "auto" || (stage->odometry && args.up.empty() && args.axis_align.empty())) {
    stage->up = Up::kAuto;  // the odometry's world is the first camera's: z up only from its depth
    return Status::ok();
  }
  if (!args.axis_align.empty()) {
    auto parsed = drivers::parse_axis_align_option(args.axis_align);
    if (!parsed) return parsed.status().with_context("--axis-align");
    const drivers::AxisAlignOption& a = *parsed;
    if (!stage->odometry) {
      so->axis_align = a;
      return Status::ok();
    }
    if (a.mode == drivers::AxisAlignOption::Mode::kFromSource) {
      return Status(StatusCode::kInvalidArgument,
                    "--axis-align source with --poses odometry: the odometry's world is the first camera's, not the "
                    "source's; give a matrix, identity, or --up");
    }
    stage->up = Up::kMatrix;
    stage->axis_align = a.mode == drivers::AxisAlignOption::Mode::kMatrix ? a.matrix : Eigen::Matrix4d::Identity();
    return Status::ok();
  }
  if (!args.up.empty()) {
    auto parsed = drivers::parse_up_option(args.up);
    if (!parsed) return parsed.status().with_context("--up");
    const drivers::AxisAlignOption& a = *parsed;
    if (!stage->odometry) {
      so->axis_align = a;
      return Status::ok();
    }
    stage->up = Up::kVector;  // in the first camera's axes
    stage->up_vector = a.up;
  }
  return Status::ok();
}

}  // namespace

Expected<drivers::SourceOptions> source_options(const SourceArgs& args, int64_t frames) {
  drivers::SourceOptions so;
  so.max_frames = frames;
  session::PoseStageOptions stage;
  EP_RETURN_IF_ERROR(pose_stage_options(args, &stage, &so));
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
  session::PoseStageOptions stage;
  drivers::SourceOptions applied_by_the_source;  // already in `so`
  EP_RETURN_IF_ERROR(pose_stage_options(r.source, &stage, &applied_by_the_source));
  stage.trajectory_out = r.trajectory.trajectory_out;
  auto pose_stage = session::PoseStage::create(*s.ctx, *s.kernels, stage, info);
  if (!pose_stage) return pose_stage.status().with_context("poses");
  s.pose_stage = std::move(pose_stage).value();

  if (!s.source->scene_points().empty() && !r.pipeline.multiview()) {
    std::fprintf(stderr,
                 "embodied %s: the source's %zu scene points are multi-view mode's input; continuous mode takes each "
                 "view's own points or its depth\n",
                 r.command, s.source->scene_points().size() / 3);
  }

  perception::DetectorCapacities& cap = s.capacities;
  cap.window_views = r.pipeline.window;
  if (r.points_per_frame) cap.points_per_frame = r.points_per_frame;
  fit_to_source(cap, info);
  if (r.pipeline.voxels) cap.voxels = r.pipeline.voxels;
  else if (r.pipeline.multiview()) cap.voxels = cap.scene_points;
  cap.max_boxes = r.max_boxes;

  const drivers::QueuePolicy policy =
      info.live && r.drop_when_live ? drivers::QueuePolicy::kDropOldest : drivers::QueuePolicy::kWait;
  auto queue = drivers::FrameQueue::create(4, info.capacities(), policy);
  if (!queue) return queue.status().with_context("queue");
  s.queue = std::move(queue).value();
  return s;
}

}  // namespace ep::cli
