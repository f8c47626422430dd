#include "embodied/drivers/capture/capture_thread.h"

#include "embodied/drivers/capture/shutdown.h"
#include "embodied/core/alloc_stats.h"
#include "embodied/core/log.h"

namespace ep::drivers {

CaptureThread::CaptureThread(FrameSource& source, FrameQueue& queue, PoseSource* poses, CaptureOptions options)
    : source_(source), queue_(queue), poses_(poses), options_(options) {
  if (options_.every == 0) options_.every = 1;
}

CaptureThread::~CaptureThread() {
  request_stop();
  join();
}

Status CaptureThread::start() {
  if (thread_.joinable()) return Status::error(StatusCode::kFailedPrecondition, "capture thread already started");
  running_ = true;
  thread_ = std::thread([this] { run(); });
  return Status::ok();
}

void CaptureThread::request_stop() { stop_ = true; }

void CaptureThread::join() {
  if (thread_.joinable()) thread_.join();
}

CaptureStats CaptureThread::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

Status CaptureThread::end_status() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return end_;
}

void CaptureThread::run() {
  alloc::register_project_thread();
  // kUnavailable from a camera means unplugged (it reconnects); from a finite sequence, its end.
  const bool retry_unavailable = source_.info().live && source_.info().frame_count < 0;
  Status end;
  auto count = [this](uint64_t CaptureStats::*field) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++(stats_.*field);
  };
  for (;;) {
    if (stop_ || shutdown_requested()) break;
    if (options_.max_frames >= 0 && int64_t(stats().frames) >= options_.max_frames) break;
    Frame* frame = queue_.begin_write();
    if (!frame) break;  // queue closed by the consumer
    const Status s = source_.next(*frame, options_.frame_timeout);
    if (s.is_ok()) {
      if (frame->index % options_.every != 0) {
        queue_.abort_write();
        count(&CaptureStats::skipped_stride);
        continue;
      }
      if (poses_) apply_pose_source(*poses_, *frame, options_.pose_timeout);
      if (frame->pose == PoseState::kRejected) {
        count(&CaptureStats::poses_rejected);
        EP_LOG_WARNING("%s", frame->pose_status.message());
      } else if (frame->pose == PoseState::kNone) {
        count(&CaptureStats::poses_missing);
      }
      queue_.commit_write();
      count(&CaptureStats::frames);
      continue;
    }
    queue_.abort_write();
    switch (s.code()) {
      case StatusCode::kTimeout:
        count(&CaptureStats::timeouts);
        continue;
      case StatusCode::kCorruptData:
        count(&CaptureStats::corrupt);
        EP_LOG_WARNING("skipped a frame: %s", s.message());
        continue;
      case StatusCode::kUnavailable:
        if (retry_unavailable) {
          count(&CaptureStats::unavailable);
          std::this_thread::sleep_for(options_.unavailable_retry);
          continue;
        }
        end = s;
        break;
      default:
        end = s;
        break;
    }
    break;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    end_ = end;
  }
  queue_.close();
  running_ = false;
}

}  // namespace ep::drivers
