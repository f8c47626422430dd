#include "tools/embodied/run_common.h"

#include <cinttypes>
#include <cstdio>

#include "embodied/drivers/source_factory.h"

namespace ep::cli {

void print_status_line(const Task& task, const StatusLine& l) {
  char answer[160];
  task.describe_answer(answer);
  std::fprintf(stderr,
               "frame %" PRId64 ": %s; %.0f ms; %" PRIu64 " frames, %" PRIu64 " dropped, %" PRIu64
               " refused; device %.1f MiB, RSS %.1f MiB\n",
               l.frame, answer, l.latency_ms, l.frames, l.dropped, l.refused, double(l.device_bytes) / (1 << 20),
               double(l.rss_bytes) / (1 << 20));
}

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

Status pose_stage_options(const RunOptions& o, session::PoseStageOptions* stage, drivers::SourceOptions* so) {
  using Up = session::PoseStageOptions::Up;
  stage->odometry = o.poses == "odometry";
  stage->trajectory_out = o.trajectory_out;
  if (o.up == "auto" || (stage->odometry && o.up.empty() && o.axis_align.empty())) {
    stage->up = Up::kAuto;  // the odometry's world is the first camera's: z up only from its depth
    return Status::ok();
  }
  if (!o.axis_align.empty()) {
    EP_ASSIGN_OR_RETURN(drivers::AxisAlignOption a, drivers::parse_axis_align_option(o.axis_align));
    if (!stage->odometry) {
      so->axis_align = a;
      return Status::ok();
    }
    if (a.mode == drivers::AxisAlignOption::Mode::kFromSource)
      return Status(StatusCode::kInvalidArgument,
                    "--axis-align source with --poses odometry: the odometry's world is the first camera's, not the "
                    "source's; give a matrix, identity, or --up");
    stage->up = Up::kMatrix;
    stage->axis_align = a.mode == drivers::AxisAlignOption::Mode::kMatrix ? a.matrix : Eigen::Matrix4d::Identity();
    return Status::ok();
  }
  if (!o.up.empty()) {
    EP_ASSIGN_OR_RETURN(drivers::AxisAlignOption a, drivers::parse_up_option(o.up));
    if (!stage->odometry) {
      so->axis_align = a;
      return Status::ok();
    }
    stage->up = Up::kVector;  // in the first camera's axes
    stage->up_vector = a.up;
  }
  return Status::ok();
}

const AnswerExtras& PoseStageExtras::make(const session::PoseStage& stage) {
  size_t nl = 0, nm = 0;
  if (stage.odometry()) latency_[nl++] = {"odometry", stage.last_odometry_ms()};
  const session::PoseStageCounters& c = stage.counters();
  counters_[0] = {"odometry_lost", c.odometry_lost};
  counters_[1] = {"odometry_resets", c.odometry_resets};
  counters_[2] = {"waiting_for_up", c.waiting_for_up};
  if (!stage.world_json().empty()) members_[nm++] = {"world", stage.world_json()};
  extras_.latency = std::span<const perception::StageLatency>(latency_, nl);
  extras_.counters = stage.odometry() ? std::span<const perception::NamedCounter>(counters_, 3)
                                      : std::span<const perception::NamedCounter>(counters_ + 2, 1);
  extras_.members = std::span<const perception::JsonMember>(members_, nm);
  return extras_;
}

void print_world_fix(const session::PoseStage& stage, const char* command) {
  const session::WorldFix* w = stage.world();
  if (!stage.fixed_now() || !w) return;
  const Eigen::Vector3d& u = w->up_in_first_camera;
  if (w->estimated) {
    std::fprintf(stderr,
                 "embodied %s: up (%.4f, %.4f, %.4f) in the first camera, from frame %llu: %u horizontal plane%s "
                 "(%u points), %u vertical; the world is z up from there\n",
                 command, u.x(), u.y(), u.z(), (unsigned long long)w->frame, w->estimate.horizontal_planes,
                 w->estimate.horizontal_planes == 1 ? "" : "s", w->estimate.horizontal_inliers,
                 w->estimate.vertical_planes);
  } else {
    std::fprintf(stderr, "embodied %s: up (%.4f, %.4f, %.4f) in the first camera (frame %llu)\n", command, u.x(), u.y(),
                 u.z(), (unsigned long long)w->frame);
  }
}

std::string frame_dir(const std::string& dump, int64_t frame) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "/frame_%06lld", static_cast<long long>(frame));
  return dump + buf;
}

}  // namespace ep::cli
