// The detection task of `embodied bench`, measured in the frame feed (frame_feed.h) as the other
// tasks are: every frame's latency per stage ("odometry" with --poses odometry) and, for
// --per-frame, its row are recorded into storage sized before the loop; with
// --against-full-recompute the same detector recomputing every row is pushed each frame outside
// the measured time, and whether its answer equals ours is recorded.
#pragma once

#include <cstdint>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/perception/detector.h"
#include "tools/embodied/bench/bench_options.h"
#include "tools/embodied/bench/frame_feed.h"
#include "tools/embodied/bench/stage_samples.h"
#include "tools/embodied/session.h"

namespace ep::cli {

struct LoopRecord {
  FeedRecord feed;                  // frames, the first frame, RSS, allocations after start-up
  StageSamples stages;              // frames after the first (multiview: the answer's stages)
  std::vector<double> totals;       // per frame after the first (multiview: the answer)
  std::vector<FrameRow> rows;       // --per-frame (continuous only); the first row_count are filled
  size_t row_count = 0;
  std::vector<double> full_totals;  // --against-full-recompute: its push per frame after the first
  uint64_t answers_differ = 0;      // --against-full-recompute: frames whose boxes differ
};

// Runs o.frames frames (multiview: then the answer); fails when the source delivered none.
// `full` (--against-full-recompute): the twin pushed after `det` on every frame.
Expected<LoopRecord> run_bench_loop(Session& session, perception::Detector& det, const BenchOptions& o,
                                    perception::Detector* full = nullptr);

}  // namespace ep::cli
