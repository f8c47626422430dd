// Whether two detection answers agree box by box: the same number of boxes in the same order,
// the same labels, every box parameter and score within `rel` relative (of the larger
// magnitude, at least `abs_floor` absolute for values near zero). The incremental pipeline is
// held to this against the same pipeline recomputing every row (tests, embodied bench).
#pragma once

#include <cstddef>
#include <cstdint>

#include "embodied/perception/detector.h"

namespace ep::perception {

struct AnswerDifference {
  bool same = true;
  size_t box = 0;          // the first box that differs (or the count, when the counts differ)
  double worst_rel = 0;    // the largest relative difference over all compared values
};

AnswerDifference compare_detections(const DetectionResult& a, const DetectionResult& b, double rel = 1e-4,
                                    double abs_floor = 1e-6);

}  // namespace ep::perception
