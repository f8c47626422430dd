#include "embodied/eval/grounding_metric.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <new>
#include <numeric>

#include "embodied/eval/box_iou.h"

namespace ep::eval {
namespace {

// Python's str.split() separators: White_Space plus the information separators U+001C..1F.
bool splits_words(char32_t cp) {
  switch (cp) {
    case 0x09: case 0x0A: case 0x0B: case 0x0C: case 0x0D: case 0x1C: case 0x1D: case 0x1E: case 0x1F:
    case 0x20: case 0x85: case 0xA0: case 0x1680: case 0x2028: case 0x2029: case 0x202F: case 0x205F:
    case 0x3000:
      return true;
    default:
      return cp >= 0x2000 && cp <= 0x200A;
  }
}

// Length of the separator at text[i] (0 when none); separators outside ASCII are matched on
// their UTF-8 bytes, so invalid UTF-8 simply counts as word characters.
size_t separator_length(std::string_view text, size_t i) {
  const auto b = static_cast<unsigned char>(text[i]);
  if (b < 0x80) return splits_words(b) ? 1 : 0;
  char32_t cp = 0;
  size_t len = 0;
  if ((b & 0xE0) == 0xC0) cp = b & 0x1F, len = 2;
  else if ((b & 0xF0) == 0xE0) cp = b & 0x0F, len = 3;
  else return 0;
  if (i + len > text.size()) return 0;
  for (size_t k = 1; k < len; ++k) {
    const auto c = static_cast<unsigned char>(text[i + k]);
    if ((c & 0xC0) != 0x80) return 0;
    cp = (cp << 6) | (c & 0x3F);
  }
  return splits_words(cp) ? len : 0;
}

Status check_prompt(const GroundingPrompt& p, size_t index) {
  char what[64];
  if (p.boxes.size() != p.scores.size()) {
    return Status::error(StatusCode::kInvalidArgument, "grounding prompt %zu: %zu boxes but %zu scores", index,
                         p.boxes.size(), p.scores.size());
  }
  if (p.targets.empty()) return Status::error(StatusCode::kInvalidArgument, "grounding prompt %zu: no target box", index);
  for (size_t i = 0; i < p.boxes.size(); ++i) {
    std::snprintf(what, sizeof(what), "grounding prompt %zu box %zu", index, i);
    EP_RETURN_IF_ERROR(check_box(p.boxes[i], what));
    if (!std::isfinite(p.scores[i])) {
      return Status::error(StatusCode::kInvalidArgument, "grounding prompt %zu box %zu: score is not finite", index, i);
    }
  }
  for (size_t i = 0; i < p.targets.size(); ++i) {
    std::snprintf(what, sizeof(what), "grounding prompt %zu target %zu", index, i);
    EP_RETURN_IF_ERROR(check_box(p.targets[i], what));
  }
  return Status::ok();
}

Expected<GroundingReport> evaluate(std::span<const GroundingPrompt> prompts, std::span<const double> thresholds,
                                   size_t top_k) {
  for (double t : thresholds) {
    if (!(t >= 0 && t < 1)) {
      return Status::error(StatusCode::kInvalidArgument, "grounding: IoU threshold %g outside [0, 1)", t);
    }
  }
  if (top_k == 0) return Status(StatusCode::kInvalidArgument, "grounding: top_k must be at least 1");
  const size_t nt = thresholds.size();
  GroundingReport report;
  report.iou_thresholds.assign(thresholds.begin(), thresholds.end());
  report.top_k = top_k;
  for (const char* name : {"Overall", "Easy", "Hard", "View-Dep", "View-Indep", "Unique", "Multi"}) {
    GroundingSplit s;
    s.name = name;
    s.top1_hits.assign(nt, 0);
    s.topk_hits.assign(nt, 0);
    report.splits.push_back(std::move(s));
  }

  std::vector<size_t> order;
  std::vector<double> best_iou;  // per box rank: max IoU over the targets
  for (size_t p = 0; p < prompts.size(); ++p) {
    const GroundingPrompt& prompt = prompts[p];
    EP_RETURN_IF_ERROR(check_prompt(prompt, p));
    order.resize(prompt.boxes.size());
    std::iota(order.begin(), order.end(), size_t{0});
    std::stable_sort(order.begin(), order.end(),
                     [&](size_t a, size_t b) { return prompt.scores[a] > prompt.scores[b]; });
    const size_t k = std::min(top_k, order.size());
    best_iou.assign(k, 0.0);
    for (size_t r = 0; r < k; ++r) {
      for (const Box9& target : prompt.targets) {
        EP_ASSIGN_OR_RETURN(const double iou, box_iou(prompt.boxes[order[r]], target));
        best_iou[r] = std::max(best_iou[r], iou);
      }
    }
    const bool hard = prompt.distractors > 3, unique = prompt.distractors == 0;
    const bool view_dep = is_view_dependent(prompt.text);
    GroundingSplit* members[] = {&report.splits[0], &report.splits[hard ? 2 : 1], &report.splits[view_dep ? 3 : 4],
                                 &report.splits[unique ? 5 : 6]};
    for (GroundingSplit* s : members) {
      ++s->prompts;
      for (size_t t = 0; t < nt; ++t) {
        const bool top1 = k > 0 && best_iou[0] > thresholds[t];
        const bool topk = std::any_of(best_iou.begin(), best_iou.end(), [&](double v) { return v > thresholds[t]; });
        s->top1_hits[t] += top1;
        s->topk_hits[t] += topk;
      }
    }
  }
  for (GroundingSplit& s : report.splits) {
    const double n = static_cast<double>(std::max<size_t>(s.prompts, 1));
    for (size_t t = 0; t < nt; ++t) {
      s.top1.push_back(s.top1_hits[t] / n);
      s.topk.push_back(s.topk_hits[t] / n);
    }
  }
  return report;
}

}  // namespace

const GroundingSplit* GroundingReport::find(std::string_view name) const {
  for (const GroundingSplit& s : splits) {
    if (s.name == name) return &s;
  }
  return nullptr;
}

bool is_view_dependent(std::string_view text) {
  static constexpr std::string_view kWords[] = {"front",  "behind",   "back",      "left",    "right",
                                                "facing", "leftmost", "rightmost", "looking", "across"};
  size_t i = 0;
  while (i < text.size()) {
    size_t sep = 0;
    while (i < text.size() && (sep = separator_length(text, i)) > 0) i += sep;
    const size_t start = i;
    while (i < text.size() && separator_length(text, i) == 0) ++i;
    const std::string_view word = text.substr(start, i - start);
    if (!word.empty() && std::find(std::begin(kWords), std::end(kWords), word) != std::end(kWords)) return true;
  }
  return false;
}

Expected<GroundingReport> evaluate_grounding(std::span<const GroundingPrompt> prompts,
                                             std::span<const double> iou_thresholds, size_t top_k) {
  try {
    return evaluate(prompts, iou_thresholds, top_k);
  } catch (const std::bad_alloc&) {
    return Status(StatusCode::kOutOfMemory, "grounding: out of memory");
  }
}

}  // namespace ep::eval
