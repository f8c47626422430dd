// The figures `embodied bench` reports, and their two forms: one JSON object (--json; the keys
// are documented and checked by tests/tools/check_bench_json.py) or a table for people; and the
// --per-frame JSON lines.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/vk/graph.h"
#include "tools/embodied/bench/recompute.h"
#include "tools/embodied/bench/reference_run.h"
#include "tools/embodied/bench/stage_samples.h"

namespace ep::cli {

struct BenchReport {
  std::string task = "detect";
  std::string source, model, mode, device;
  bool fp16_weights = false;
  uint64_t frames = 0, refused = 0;
  double startup_ms = 0, first_frame_ms = 0;
  std::vector<std::pair<std::string, Summary>> latency;  // per stage, then "total"
  uint64_t peak_rss = 0, steady_rss = 0, rss_after_first = 0;
  uint64_t host_arena = 0;
  vk::Footprint device_bytes;
  uint64_t binary_bytes = 0;
  uint64_t heap_after_startup = 0, vulkan_after_startup = 0;
  bool heap_hooks_installed = false;
  double driver_allocations_per_frame = 0;
  size_t last_boxes = 0;
  uint32_t voxels = 0;
  uint64_t voxel_overflow = 0;
  uint64_t voxels_evicted = 0, full_recomputes = 0;    // the rolling map (cumulative)
  std::optional<Summary> full_recompute_total;         // --against-full-recompute
  uint64_t answers_differ = 0;
  uint32_t occupied_cells = 0;        // occupancy: the last answer's
  std::vector<uint8_t> labels;        // occupancy: the last answer's grid (compared with the reference's)
  uint32_t visual_tokens = 0;         // ground: the last scene state's
  std::vector<PromptAnswer> prompts;  // ground: the last scene state's answers
  std::optional<double> cells_agree;  // occupancy --reference: the last answers' cells with the same label
  double wall_s = 0;
  std::vector<RecomputeRow> recompute;
  std::optional<ReferenceRun> reference;
};

// The JSON object as one line on stdout.
Status write_json_report(const BenchReport& r);
// The table on stdout.
void print_report(const BenchReport& r);

// One JSON line per row; `names` are the stage names the rows' stage_ms index.
Status write_per_frame(const std::string& path, const std::vector<FrameRow>& rows, size_t count,
                       const std::vector<std::string>& names);

}  // namespace ep::cli
