// What the bench loop records: latency samples per stage, one row per frame for --per-frame, and
// their summaries (median, p95). Sized before the loop, filled in it without allocation.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace ep::cli {

// Latency samples per stage name (names are the pipeline's static stage strings).
class StageSamples {
 public:
  static constexpr size_t kMaxStages = 24;
  void reserve(size_t frames);
  // The stage's index (kMaxStages when there is no room for another name).
  size_t index(const char* name);
  size_t add(const char* name, double ms);
  size_t size() const { return count_; }
  const char* name(size_t i) const { return names_[i]; }
  const std::vector<double>& samples(size_t i) const { return samples_[i]; }

 private:
  const char* names_[kMaxStages] = {};
  std::vector<double> samples_[kMaxStages];
  size_t count_ = 0;
};

// One frame's figures, kept for --per-frame.
struct FrameRow {
  int64_t frame = -1;
  double total_ms = 0;
  double stage_ms[StageSamples::kMaxStages] = {};
  bool has_stage[StageSamples::kMaxStages] = {};
  uint32_t points = 0, voxels = 0, boxes = 0;
  std::array<uint32_t, 4> head_rows{};
  uint64_t rss_bytes = 0;  // after this frame
};

struct Summary {
  double median = 0, p95 = 0;  // p95 by nearest rank
  size_t n = 0;
};
Summary summarise(std::vector<double> v);

}  // namespace ep::cli
