// A small harness around rotated_nms for tests: boxes and scores in vectors, a workspace sized
// for them, and the answer as (candidate, label, score) rows.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "embodied/perception/rotated_nms.h"

namespace ep::test {

struct NmsRow {
  uint32_t candidate;
  uint32_t label;
  float score;
  bool operator==(const NmsRow&) const = default;
};

struct NmsCase {
  uint32_t num_classes = 1;
  std::vector<float> boxes;   // [M][9]
  std::vector<float> scores;  // [M][C]

  // A box in the ground plane: (x, y, dx, dy, yaw), z = 0.5, dz = 1, pitch 0.1, roll -0.2.
  void add(float x, float y, float dx, float dy, float yaw, std::vector<float> class_scores);
  uint32_t size() const { return uint32_t(boxes.size() / 9); }
};

struct NmsRun {
  Status status;
  perception::NmsSummary summary;
  std::vector<NmsRow> rows;
  std::vector<float> boxes;  // [rows][9]
};

NmsRun run_nms(const NmsCase& c, perception::NmsOptions options = {},
               uint64_t max_overlap_pairs = UINT64_MAX, size_t output_capacity = SIZE_MAX);

// The same semantics written directly: per class, sort, and compare each kept box with every
// later one (bev_iou with the lower index first). O(n^2) per class.
std::vector<NmsRow> brute_force_nms(const NmsCase& c, float score_thr = 0.01f, double iou_thr = 0.5);

}  // namespace ep::test
