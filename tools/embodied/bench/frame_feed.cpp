#include "tools/embodied/bench/frame_feed.h"

#include <chrono>

#include "embodied/core/process_memory.h"
#include "embodied/drivers/capture/capture_thread.h"
#include "embodied/session/frame_input.h"

namespace ep::cli {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

}  // namespace

void add_feed_figures(const FeedRecord& feed, BenchReport& r) {
  r.frames = feed.frames;
  r.refused = feed.refused;
  r.first_frame_ms = feed.first_frame_ms;
  ProcessMemory mem;
  if (auto m = read_process_memory()) mem = *m;
  r.peak_rss = mem.peak_rss_bytes;
  r.steady_rss = feed.rss.empty() ? mem.rss_bytes : feed.rss.back();
  r.rss_after_first = feed.rss.empty() ? mem.rss_bytes : feed.rss.front();
  const auto exe = file_bytes("/proc/self/exe");
  r.binary_bytes = exe ? *exe : 0;
  r.heap_after_startup = feed.heap.project();
  r.vulkan_after_startup = feed.vulkan_created;
  r.heap_hooks_installed = alloc::hooks_installed();
  r.driver_allocations_per_frame = double(feed.heap.driver + feed.heap.codec) / double(feed.frames);
}

Expected<FeedRecord> feed_frames(Session& session, MeasuredTask& task, const BenchOptions& o) {
  drivers::FrameQueue& queue = *session.queue;
  vk::Context& ctx = *session.ctx;
  ep::session::PoseStage& poses = *session.pose_stage;
  drivers::CaptureOptions copt;
  copt.max_frames = o.frames;
  drivers::CaptureThread capture(*session.source, queue, session.poses.get(), copt);

  FeedRecord r;
  r.rss.reserve(size_t(o.frames) + 1);
  ctx.seal();
  if (Status s = capture.start(); !s.is_ok()) {
    ctx.unseal_for_teardown();
    return s.with_context("capture");
  }
  alloc::Counts heap_before;
  vk::CreationCounts vk_before;
  Status loop_status;
  for (;;) {
    drivers::Frame* f = queue.begin_read(std::chrono::milliseconds(200));
    if (!f) {
      if (queue.closed()) break;
      continue;
    }
    const bool first = r.frames == 0;
    if (first) {  // start-up ends here: everything exists, the capture thread runs
      heap_before = alloc::snapshot();
      vk_before = ctx.creation_counts();
    }
    const auto t0 = Clock::now();
    if (Status p = poses.apply(*f); !p.is_ok()) {  // a tracking loss ends the run
      queue.end_read();
      loop_status = p.with_context("poses");
      break;
    }
    const double pose_ms = ms_since(t0);
    const perception::FrameInput input = session::to_frame_input(*f);
    Status s = task.push(input, first, pose_ms);
    const double ms = ms_since(t0);
    Status used = poses.used(*f, s.is_ok(), s.is_ok() ? nullptr : s.message());
    if (s.is_ok() && used.is_ok()) s = task.compare(input);
    queue.end_read();
    if (!used.is_ok()) {
      loop_status = used.with_context("--trajectory-out");
      break;
    }
    if (!s.is_ok()) {
      if (s.code() == StatusCode::kInvalidArgument || s.code() == StatusCode::kCapacityExceeded) {
        ++r.refused;  // counted; the loop goes on
        continue;
      }
      loop_status = s;
      break;
    }
    if (first) {
      r.first_frame_ms = ms;
      release_freed_heap();  // what compiling the pipelines left (as embodied run does)
      release_compiler_code();
    }
    ++r.frames;
    uint64_t rss = 0;
    if (auto m = read_process_memory(); m && r.rss.size() < r.rss.capacity()) r.rss.push_back(rss = m->rss_bytes);
    task.accepted(first, ms, rss);
  }
  if (loop_status.is_ok() && o.pipeline.multiview() && r.frames) loop_status = task.finish();
  r.heap = alloc::difference(alloc::snapshot(), heap_before);
  const vk::CreationCounts vk_after = ctx.creation_counts();
  r.vulkan_created = (vk_after.objects - vk_before.objects) + (vk_after.allocations - vk_before.allocations) +
                     (vk_after.refused - vk_before.refused);
  capture.request_stop();
  queue.close();
  capture.join();
  ctx.unseal_for_teardown();
  if (!loop_status.is_ok()) return loop_status.with_context("inference");
  if (r.frames == 0) return Status(StatusCode::kUnavailable, "source: the source delivered no frame");
  return r;
}

}  // namespace ep::cli
