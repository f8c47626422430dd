// The official visual-grounding metric (GroundingMetric; the benchmark calls it "AP@0.25"):
// a prompt is found at threshold t when any of its top-k predicted boxes by score (k = 10 for
// the benchmark) has an IoU > t (strictly) with any of its ground-truth boxes, and the score is
// found / #prompts. Top-1 (the answer a robot acts on) is reported beside the benchmark's
// top-10. Splits, as the official dataset defines them:
//   Hard: more than 3 distractors (objects of the target's class besides the target), else Easy;
//   Unique: no distractor, else Multi;
//   View-Dep: a whitespace-separated word of the text is one of front, behind, back, left,
//   right, facing, leftmost, rightmost, looking, across (exact words: "left," does not count),
//   else View-Indep; and Overall.
// An empty split scores 0, as the official division by max(count, 1) does. Score ties keep the
// lower box index first (the official argsort leaves them unspecified).
#pragma once

#include <cstddef>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/eval/box9.h"

namespace ep::eval {

struct GroundingPrompt {
  std::string text;
  std::vector<Box9> boxes;    // every predicted box (all queries)
  std::vector<double> scores; // one per box
  std::vector<Box9> targets;  // ground truth: one or several boxes
  size_t distractors = 0;
};

struct GroundingSplit {
  std::string name;                // Overall, Easy, Hard, View-Dep, View-Indep, Unique, Multi
  size_t prompts = 0;
  std::vector<size_t> top1_hits;   // per threshold
  std::vector<size_t> topk_hits;
  std::vector<double> top1;        // hits / max(prompts, 1)
  std::vector<double> topk;
};

struct GroundingReport {
  std::vector<double> iou_thresholds;
  size_t top_k = 0;
  std::vector<GroundingSplit> splits;  // in the order listed above
  const GroundingSplit* find(std::string_view name) const;
};

bool is_view_dependent(std::string_view text);

// kInvalidArgument (naming the prompt) when scores and boxes differ in count, a prompt has no
// target, a box or score is not finite, a size is negative, or a threshold is outside [0, 1).
Expected<GroundingReport> evaluate_grounding(std::span<const GroundingPrompt> prompts,
                                             std::span<const double> iou_thresholds, size_t top_k);
inline Expected<GroundingReport> evaluate_grounding(std::span<const GroundingPrompt> prompts) {
  static constexpr double kOfficial[] = {0.25, 0.5};
  return evaluate_grounding(prompts, kOfficial, 10);
}

}  // namespace ep::eval
