#include "tools/embodied/run_common.h"

#include <cinttypes>
#include <cstdio>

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

std::string frame_dir(const std::string& dump, int64_t frame) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "/frame_%06lld", static_cast<long long>(frame));
  return dump + buf;
}

}  // namespace ep::cli
