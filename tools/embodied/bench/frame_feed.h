// The frame loop every task of `embodied bench` is measured in: the capture thread feeds the
// session's pose stage and then the task through the session's queue, with no output writers.
// Start-up ends when the first frame is in the queue; every later allocation is counted (heap
// through the interposers, Vulkan creations through the sealed context). The task times its own
// work and keeps its samples in storage it sized before the loop.
#pragma once

#include <cstdint>
#include <vector>

#include "embodied/core/alloc_stats.h"
#include "embodied/core/status.h"
#include "embodied/perception/frame_input.h"
#include "tools/embodied/bench/bench_options.h"
#include "tools/embodied/bench/bench_report.h"
#include "tools/embodied/session.h"

namespace ep::cli {

class MeasuredTask {
 public:
  virtual ~MeasuredTask() = default;
  // One frame; `first` when it is the first (pipelines compile then: kept out of the samples);
  // `pose_ms` is the pose stage's time for it. Invalid or over-capacity frames are refusals.
  virtual Status push(const perception::FrameInput& frame, bool first, double pose_ms) = 0;
  // Work on the same frame outside its measured time, after the pose stage has its outcome (a
  // twin to compare with); its error counts as the frame's.
  virtual Status compare(const perception::FrameInput&) { return Status::ok(); }
  // A frame pushed and compared without error: its time with the pose stage's, and the resident
  // set after it (0 when unknown).
  virtual void accepted(bool /*first*/, double /*ms*/, uint64_t /*rss_bytes*/) {}
  // Multiview: the answer for the pushed views.
  virtual Status finish() = 0;
};

struct FeedRecord {
  uint64_t frames = 0, refused = 0;
  double first_frame_ms = 0;       // the first frame's push with its pose stage
  std::vector<uint64_t> rss;       // after each frame
  alloc::Counts heap;              // after start-up
  uint64_t vulkan_created = 0;     // objects, allocations and refused requests after start-up
};

// Runs o.frames frames (multiview: then finish()); fails when the source delivered none.
Expected<FeedRecord> feed_frames(Session& session, MeasuredTask& task, const BenchOptions& o);

// The feed's figures in the report: frames, the first frame, RSS, allocations after start-up,
// the binary's size.
void add_feed_figures(const FeedRecord& feed, BenchReport& report);

}  // namespace ep::cli
