// Semantic-occupancy mIoU as the official EmbodiedScan benchmark computes it (OccupancyMetric):
// counts are accumulated over all samples (dataset level, not averaged per scene) on the cells
// whose ground truth is not 255 (unlabelled or not visible):
//   - class j >= 1: TP = #(gt = j and pred = j), G = #(gt = j), P = #(pred = j);
//   - row 0 is geometric, occupied against free: TP = #(gt != 0 and pred != 0), G = #(gt != 0),
//     P = #(pred != 0);
//   - IoU = TP / (G + P - TP); a row with an empty union (NaN) is skipped; the mean is over the
//     rows left, row 0 included (it is named "empty" but measures occupancy).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "embodied/core/status.h"

namespace ep::eval {

inline constexpr uint8_t kOccupancyIgnore = 255;

struct OccupancyClassIou {
  int label = 0;
  uint64_t true_positive = 0, ground_truth = 0, predicted = 0;
  double iou = 0;      // NaN when the union is empty
  bool valid = false;  // counted in the mean
};

class OccupancyMiou {
 public:
  // `num_classes` includes class 0 (81 for EmbodiedScan: empty and 80 classes); at most 255.
  static Expected<OccupancyMiou> create(int num_classes);

  // One sample's grids, the same cells in the same order. gt values: 0..num_classes-1 or 255;
  // pred values: 0..num_classes-1. Anything else is kInvalidArgument naming the cell, and the
  // sample is not counted.
  Status add_sample(std::span<const uint8_t> gt, std::span<const uint8_t> pred);

  std::vector<OccupancyClassIou> per_class() const;
  double mean_iou() const;  // NaN when no row is valid
  size_t samples() const { return samples_; }

 private:
  explicit OccupancyMiou(int num_classes);
  int num_classes_ = 0;
  size_t samples_ = 0;
  std::vector<uint64_t> tp_, gt_, pred_;  // per row
};

struct OccupiedCell {  // one row of the ground-truth list: cell index and label
  int32_t x = 0, y = 0, z = 0;
  int32_t label = 0;
};

// The official ground-truth grid ([x][y][z], z fastest): 0 everywhere, each listed cell set to
// its label (labels outside 1..num_classes-1 become 255), and cells whose `visible` entry is 0
// set to 255 (an empty `visible` means every cell is visible). A cell outside the grid is
// kInvalidArgument.
Expected<std::vector<uint8_t>> occupancy_ground_truth(std::array<int, 3> shape, std::span<const OccupiedCell> cells,
                                                      std::span<const uint8_t> visible, int num_classes);

}  // namespace ep::eval
