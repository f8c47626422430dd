#include "tools/embodied/run_common.h"

#include <cinttypes>
#include <cstdio>

namespace ep::cli {

void print_status_line(const Task& task, const StatusLine& l) {
  char answer[160] = "view taken";
  if (!l.view_only) task.describe_answer(answer);
  std::fprintf(stderr,
               "frame %" PRId64 ": %s; %.0f ms; %" PRIu64 " frames, %" PRIu64 " dropped, %" PRIu64
               " refused; device %.1f MiB, RSS %.1f MiB\n",
               l.frame, answer, l.latency_ms, l.frames, l.dropped, l.refused, double(l.device_bytes) / (1 << 20),
               double(l.rss_bytes) / (1 << 20));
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
