#include "nms_case.h"

#include <algorithm>
#include <numeric>

#include "embodied/perception/bev_iou.h"

namespace ep::test {

void NmsCase::add(float x, float y, float dx, float dy, float yaw, std::vector<float> class_scores) {
  const float box[9] = {x, y, 0.5f, dx, dy, 1.0f, yaw, 0.1f, -0.2f};
  boxes.insert(boxes.end(), box, box + 9);
  class_scores.resize(num_classes, 0.0f);
  scores.insert(scores.end(), class_scores.begin(), class_scores.end());
}

NmsRun run_nms(const NmsCase& c, perception::NmsOptions options, uint64_t max_overlap_pairs,
               size_t output_capacity) {
  perception::NmsCapacity capacity = perception::nms_worst_case_capacity(c.size(), c.num_classes);
  capacity.max_overlap_pairs = std::min(capacity.max_overlap_pairs, max_overlap_pairs);
  std::vector<std::byte> memory(perception::rotated_nms_workspace_bytes(capacity));
  const size_t n = std::min<size_t>(output_capacity, size_t(c.size()) * c.num_classes);
  std::vector<float> boxes(n * 9), scores(n);
  std::vector<uint32_t> labels(n), candidates(n);
  auto r = perception::rotated_nms({c.boxes, c.scores, c.num_classes}, options, {capacity, memory},
                                   {boxes, labels, scores, candidates});
  NmsRun run;
  if (!r.has_value()) {
    run.status = r.status();
    return run;
  }
  run.summary = *r;
  for (uint32_t i = 0; i < r->boxes; ++i) run.rows.push_back({candidates[i], labels[i], scores[i]});
  boxes.resize(size_t(r->boxes) * 9);
  run.boxes = boxes;
  return run;
}

std::vector<NmsRow> brute_force_nms(const NmsCase& c, float score_thr, double iou_thr) {
  const uint32_t m = c.size();
  std::vector<perception::BevBox> g(m);
  for (uint32_t i = 0; i < m; ++i) {
    const float* b = &c.boxes[size_t(i) * 9];
    g[i] = perception::make_bev_box({b[0], b[1], b[3], b[4], b[6]});
  }
  std::vector<NmsRow> out;
  for (uint32_t k = 0; k < c.num_classes; ++k) {
    auto score = [&](uint32_t i) { return c.scores[size_t(i) * c.num_classes + k]; };
    std::vector<uint32_t> order;
    for (uint32_t i = 0; i < m; ++i)
      if (score(i) > score_thr) order.push_back(i);
    std::stable_sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) { return score(a) > score(b); });
    std::vector<bool> suppressed(order.size(), false);
    for (size_t a = 0; a < order.size(); ++a) {
      if (suppressed[a]) continue;
      out.push_back({order[a], k, score(order[a])});
      for (size_t b = a + 1; b < order.size(); ++b) {
        const uint32_t lo = std::min(order[a], order[b]), hi = std::max(order[a], order[b]);
        if (perception::bev_iou(g[lo], g[hi]) > iou_thr) suppressed[b] = true;
      }
    }
  }
  return out;
}

}  // namespace ep::test
