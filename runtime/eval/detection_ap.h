// AP25 / AP50 of 9-DoF detections as the official EmbodiedScan benchmark computes them
// (IndoorDetMetric with indoor_eval's eval_det_cls / eval_map_recall):
//   - predicted boxes with a face area w·l, w·h or h·l below 2e-4 m² have all three extents
//     clamped to at least 0.02 m (ground truth is left alone);
//   - per class, the detections of all scenes are sorted by descending score (ties keep input
//     order: scene, then detection; the official unstable sort breaks them arbitrarily);
//   - each detection takes the ground-truth box of its scene and class with the largest IoU
//     (the first of equal ones), matched or not; it is a true positive when that IoU > the
//     threshold (strictly) and the box is not yet matched, otherwise a false positive, with no
//     fallback to the second-best box; thresholds are matched independently;
//   - AP is VOC all-point AP on recall = cumTP / n_gt, precision = cumTP / max(cumTP + cumFP, eps);
//   - classes with ground truth and no detections score AP 0; classes without ground truth
//     (0/0 recall, NaN in the official code) are dropped; mAP and mAR are unweighted means of
//     AP and final recall over the classes left. Ground truth with a negative label
//     ("dontcare") is ignored.
// Computed in double precision (the official AP is float32): expect ~1e-7 differences.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/eval/box9.h"

namespace ep::eval {

struct Detection {
  Box9 box;
  int32_t label = 0;
  double score = 0;
};
struct GroundTruthBox {
  Box9 box;
  int32_t label = 0;
};
// One evaluation "image": a scene for multi-view detection, a (scene, sweep) for continuous.
struct SceneDetections {
  std::vector<Detection> detections;
  std::vector<GroundTruthBox> ground_truth;
};

struct ClassAp {
  int32_t label = 0;
  size_t ground_truth = 0;       // boxes of this class over all scenes
  size_t detections = 0;
  std::vector<double> ap;        // per threshold
  std::vector<double> recall;    // final recall per threshold
};
struct DetectionApReport {
  std::vector<double> iou_thresholds;
  std::vector<ClassAp> classes;  // ascending label; only classes with ground truth
  std::vector<double> mean_ap;   // per threshold; NaN when no class has ground truth
  std::vector<double> mean_recall;
};

// The official prediction clamp, exposed for tests and tools.
Box9 sanitize_predicted_box(const Box9& box);

// VOC all-point AP of a precision-recall curve given in detection order.
double voc_all_point_ap(std::span<const double> recall, std::span<const double> precision);

// kInvalidArgument (naming scene and box) for a box that is not finite or has a negative size,
// a negative detection label, a non-finite score, or a threshold outside [0, 1).
Expected<DetectionApReport> evaluate_detection_ap(std::span<const SceneDetections> scenes,
                                                  std::span<const double> iou_thresholds);
inline Expected<DetectionApReport> evaluate_detection_ap(std::span<const SceneDetections> scenes) {
  static constexpr double kOfficial[] = {0.25, 0.5};
  return evaluate_detection_ap(scenes, kOfficial);
}

}  // namespace ep::eval
