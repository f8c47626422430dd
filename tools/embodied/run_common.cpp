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

std::string frame_dir(const std::string& dump, int64_t frame) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "/frame_%06lld", static_cast<long long>(frame));
  return dump + buf;
}

}  // namespace ep::cli
