// The measured loop of `embodied bench`: the capture thread feeds the session's pose stage and
// then the detector through the session's queue, with no output writers (--trajectory-out
// aside), and every frame's latency per stage ("odometry" with --poses odometry), RSS and (for
// --per-frame) its row are recorded into storage sized before the loop.
//
// Start-up ends when the first frame is in the queue: everything (model, detector, queue,
// capture thread, statistics buffers) exists then, and every later allocation is counted (heap
// through the interposers, Vulkan creations through the context, which is sealed meanwhile).
#pragma once

#include <cstdint>
#include <vector>

#include "embodied/core/alloc_stats.h"
#include "embodied/core/status.h"
#include "embodied/perception/detector.h"
#include "tools/embodied/bench/bench_options.h"
#include "tools/embodied/bench/stage_samples.h"
#include "tools/embodied/session.h"

namespace ep::cli {

struct LoopRecord {
  uint64_t frames = 0, refused = 0;
  double first_frame_ms = 0;       // pipelines compile at their first dispatch: kept out of the statistics
  StageSamples stages;             // frames after the first (multiview: the answer's stages)
  std::vector<double> totals;      // per frame after the first (multiview: the answer)
  std::vector<uint64_t> rss;       // after each frame
  std::vector<FrameRow> rows;      // --per-frame (continuous only); the first row_count are filled
  size_t row_count = 0;
  alloc::Counts heap;              // after start-up
  uint64_t vulkan_created = 0;     // objects, allocations and refused requests after start-up
  std::vector<double> full_totals;  // --against-full-recompute: its push per frame after the first
  uint64_t answers_differ = 0;      // --against-full-recompute: frames whose boxes differ
};

// Runs o.frames frames (multiview: then the answer); fails when the source delivered none.
// `full` (--against-full-recompute): the same detector recomputing every row, pushed each frame
// after `det`; its latency and whether its answer equals det's are recorded.
Expected<LoopRecord> run_bench_loop(Session& session, perception::Detector& det, const BenchOptions& o,
                                    perception::Detector* full = nullptr);

}  // namespace ep::cli
