#include "embodied/perception/answer_compare.h"

#include <algorithm>
#include <cmath>

namespace ep::perception {

AnswerDifference compare_detections(const DetectionResult& a, const DetectionResult& b, double rel, double abs_floor) {
  AnswerDifference d;
  if (a.boxes.size() != b.boxes.size()) {
    d.same = false;
    d.box = std::min(a.boxes.size(), b.boxes.size());
    return d;
  }
  auto close = [&](double x, double y) {
    const double diff = std::abs(x - y), scale = std::max(std::abs(x), std::abs(y));
    if (scale > abs_floor) d.worst_rel = std::max(d.worst_rel, diff / scale);
    return diff <= std::max(rel * scale, abs_floor);
  };
  for (size_t i = 0; i < a.boxes.size(); ++i) {
    bool ok = a.boxes[i].label == b.boxes[i].label && close(a.boxes[i].score, b.boxes[i].score);
    for (int k = 0; k < 9; ++k) ok = close(a.boxes[i].box[k], b.boxes[i].box[k]) && ok;
    if (!ok && d.same) {
      d.same = false;
      d.box = i;
    }
  }
  return d;
}

}  // namespace ep::perception
