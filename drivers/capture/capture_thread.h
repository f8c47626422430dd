// CaptureThread: the producer side of the loop. Pulls frames from a FrameSource into a
// FrameQueue slot, applies a separate PoseSource when given, and keeps count of what happened.
//
// Timeouts and broken frames are counted and skipped; a camera that disappears is retried
// (the source backs off); a recording's end or a stop request ends the thread and closes the
// queue, so the consumer drains what is left and stops. Allocation-free after start().
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <thread>

#include "embodied/drivers/capture/frame_queue.h"
#include "embodied/drivers/frame_source.h"
#include "embodied/drivers/pose_source.h"

namespace ep::drivers {

struct CaptureOptions {
  int64_t max_frames = -1;  // frames to enqueue; -1: until the source ends
  uint32_t every = 1;       // keep one frame in `every` (by source index)
  std::chrono::milliseconds frame_timeout{500};  // each FrameSource::next wait; also the stop latency
  std::chrono::milliseconds pose_timeout{200};
  std::chrono::milliseconds unavailable_retry{50};  // pause between calls while a camera is gone
};

struct CaptureStats {
  uint64_t frames = 0;         // enqueued
  uint64_t skipped_stride = 0; // left out by `every`
  uint64_t timeouts = 0;
  uint64_t corrupt = 0;
  uint64_t unavailable = 0;    // kUnavailable results from a live source (unplugged, reconnecting)
  uint64_t poses_rejected = 0; // frames whose pose failed validation
  uint64_t poses_missing = 0;  // frames without a pose
};

class CaptureThread {
 public:
  CaptureThread(FrameSource& source, FrameQueue& queue, PoseSource* poses, CaptureOptions options);
  ~CaptureThread();
  CaptureThread(const CaptureThread&) = delete;
  CaptureThread& operator=(const CaptureThread&) = delete;

  Status start();
  void request_stop();  // returns at once; the thread ends within one frame_timeout
  void join();
  bool running() const { return running_.load(); }

  CaptureStats stats() const;
  // Why the thread ended: ok for max_frames or a stop request, kUnavailable for the end of a
  // recording, the source's error otherwise.
  Status end_status() const;

 private:
  void run();

  FrameSource& source_;
  FrameQueue& queue_;
  PoseSource* poses_;
  CaptureOptions options_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> running_{false};
  mutable std::mutex mutex_;
  CaptureStats stats_;
  Status end_;
};

}  // namespace ep::drivers
