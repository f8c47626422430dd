// A small stand-in for the capture loop's binary: a source -> FrameQueue -> a stub consumer
// that writes one line per frame to a file, stopping cleanly on SIGINT / SIGTERM and writing a
// closing summary line. It says "running" on stderr after the 10th frame (its signal handlers
// are installed by then); the shutdown test signals it after that and checks the file.
//   ep_capture_stub OUTPUT_FILE SOURCE_URI [consumer_ms]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <thread>

#include "embodied/drivers/capture/capture_thread.h"
#include "embodied/drivers/capture/frame_queue.h"
#include "embodied/drivers/capture/shutdown.h"
#include "embodied/core/alloc_stats.h"
#include "embodied/drivers/source_factory.h"

using namespace ep::drivers;

int main(int argc, char** argv) {
  ep::alloc::register_project_thread();
  if (argc < 3) {
    std::fprintf(stderr, "usage: ep_capture_stub OUTPUT SOURCE [consumer_ms]\n");
    return 2;
  }
  install_shutdown_handlers();
  const int consumer_ms = argc > 3 ? std::atoi(argv[3]) : 0;
  auto source = make_frame_source(argv[2]);
  if (!source.has_value()) {
    std::fprintf(stderr, "%s\n", source.status().message());
    return 1;
  }
  if (const ep::Status s = (*source)->open(FrameCapacities{}); !s.is_ok()) {
    std::fprintf(stderr, "%s\n", s.message());
    return 1;
  }
  const SourceInfo& info = (*source)->info();
  auto queue = FrameQueue::create(4, info.capacities(), info.live ? QueuePolicy::kDropOldest : QueuePolicy::kWait);
  if (!queue.has_value()) return 1;
  std::FILE* out = std::fopen(argv[1], "w");
  if (!out) return 1;
  CaptureOptions options;
  options.frame_timeout = std::chrono::milliseconds(100);
  CaptureThread capture(**source, **queue, nullptr, options);
  if (!capture.start().is_ok()) return 1;
  uint64_t consumed = 0;
  for (;;) {
    if (shutdown_requested()) break;
    Frame* f = (*queue)->begin_read(std::chrono::milliseconds(100));
    if (!f) {
      if ((*queue)->closed()) break;  // the source ended
      continue;
    }
    // Fully buffered stdio: only a clean exit gets these lines to the file.
    std::fprintf(out, "frame %llu t=%.3f\n", (unsigned long long)f->index, f->timestamp);
    (*queue)->end_read();
    ++consumed;
    if (consumed == 10) std::fputs("running\n", stderr);  // the shutdown test signals after this
    if (consumer_ms) std::this_thread::sleep_for(std::chrono::milliseconds(consumer_ms));
  }
  capture.request_stop();
  (*queue)->close();
  capture.join();
  const QueueStats q = (*queue)->stats();
  std::fprintf(out, "end frames=%llu dropped=%llu signal=%d\n", (unsigned long long)consumed,
               (unsigned long long)q.dropped, shutdown_signal());
  std::fclose(out);
  return 0;
}
