#include "embodied/eval/detection_ap.h"

#include <algorithm>
#include <cfloat>
#include <cstdio>
#include <cmath>
#include <limits>
#include <map>
#include <new>

#include "embodied/eval/box_iou.h"

namespace ep::eval {

Box9 sanitize_predicted_box(const Box9& box) {
  const double w = box.size[0], l = box.size[1], h = box.size[2];
  Box9 out = box;
  if (w * l < 2e-4 || w * h < 2e-4 || h * l < 2e-4) {
    for (double& s : out.size) s = std::max(s, 0.02);
  }
  return out;
}

double voc_all_point_ap(std::span<const double> recall, std::span<const double> precision) {
  const size_t n = recall.size();
  std::vector<double> mrec(n + 2), mpre(n + 2);
  mrec[0] = 0, mpre[0] = 0;
  for (size_t i = 0; i < n; ++i) mrec[i + 1] = recall[i], mpre[i + 1] = precision[i];
  mrec[n + 1] = 1, mpre[n + 1] = 0;
  for (size_t i = n + 1; i > 0; --i) mpre[i - 1] = std::max(mpre[i - 1], mpre[i]);
  double ap = 0;
  for (size_t i = 0; i + 1 < n + 2; ++i) {
    if (mrec[i + 1] != mrec[i]) ap += (mrec[i + 1] - mrec[i]) * mpre[i + 1];
  }
  return ap;
}

namespace {

struct Candidate {
  size_t scene;
  size_t index;  // within the scene's detections
  double score;
};

Status check_inputs(std::span<const SceneDetections> scenes, std::span<const double> thresholds) {
  for (double t : thresholds) {
    if (!(t >= 0 && t < 1)) return Status::error(StatusCode::kInvalidArgument, "AP: IoU threshold %g outside [0, 1)", t);
  }
  char what[96];
  for (size_t s = 0; s < scenes.size(); ++s) {
    for (size_t i = 0; i < scenes[s].detections.size(); ++i) {
      const Detection& d = scenes[s].detections[i];
      std::snprintf(what, sizeof(what), "AP: scene %zu detection %zu", s, i);
      EP_RETURN_IF_ERROR(check_box(d.box, what));
      if (d.label < 0) return Status::error(StatusCode::kInvalidArgument, "%s: label %d is negative", what, d.label);
      if (!std::isfinite(d.score)) return Status::error(StatusCode::kInvalidArgument, "%s: score is not finite", what);
    }
    for (size_t i = 0; i < scenes[s].ground_truth.size(); ++i) {
      std::snprintf(what, sizeof(what), "AP: scene %zu ground truth %zu", s, i);
      EP_RETURN_IF_ERROR(check_box(scenes[s].ground_truth[i].box, what));
    }
  }
  return Status::ok();
}

Expected<DetectionApReport> evaluate(std::span<const SceneDetections> scenes, std::span<const double> thresholds) {
  EP_RETURN_IF_ERROR(check_inputs(scenes, thresholds));
  const size_t nt = thresholds.size();
  DetectionApReport report;
  report.iou_thresholds.assign(thresholds.begin(), thresholds.end());

  // Per class: its detections over all scenes, and its ground truth per scene.
  std::map<int32_t, std::vector<Candidate>> detections;
  std::map<int32_t, std::vector<std::vector<size_t>>> truth;
  for (size_t s = 0; s < scenes.size(); ++s) {
    for (size_t i = 0; i < scenes[s].detections.size(); ++i) {
      const Detection& d = scenes[s].detections[i];
      detections[d.label].push_back({s, i, d.score});
    }
    for (size_t i = 0; i < scenes[s].ground_truth.size(); ++i) {
      const int32_t label = scenes[s].ground_truth[i].label;
      if (label < 0) continue;  // dontcare
      auto& per_scene = truth[label];
      per_scene.resize(scenes.size());
      per_scene[s].push_back(i);
    }
  }

  for (auto& [label, gt_of_scene] : truth) {
    ClassAp cls;
    cls.label = label;
    for (const auto& g : gt_of_scene) cls.ground_truth += g.size();
    cls.ap.assign(nt, 0.0);
    cls.recall.assign(nt, 0.0);
    auto found = detections.find(label);
    if (found != detections.end()) {
      std::vector<Candidate>& dets = found->second;
      cls.detections = dets.size();
      std::stable_sort(dets.begin(), dets.end(), [](const Candidate& a, const Candidate& b) { return a.score > b.score; });
      std::vector<std::vector<std::vector<bool>>> matched(nt, std::vector<std::vector<bool>>(scenes.size()));
      for (size_t t = 0; t < nt; ++t)
        for (size_t s = 0; s < scenes.size(); ++s) matched[t][s].assign(gt_of_scene[s].size(), false);
      std::vector<std::vector<double>> tp(nt, std::vector<double>(dets.size(), 0.0));
      std::vector<std::vector<double>> fp(nt, std::vector<double>(dets.size(), 0.0));
      for (size_t d = 0; d < dets.size(); ++d) {
        const SceneDetections& scene = scenes[dets[d].scene];
        const Box9 box = sanitize_predicted_box(scene.detections[dets[d].index].box);
        double best = -std::numeric_limits<double>::infinity();
        size_t best_j = 0;
        const auto& gts = gt_of_scene[dets[d].scene];
        for (size_t j = 0; j < gts.size(); ++j) {
          EP_ASSIGN_OR_RETURN(const double iou, box_iou(box, scene.ground_truth[gts[j]].box));
          if (iou > best) best = iou, best_j = j;
        }
        for (size_t t = 0; t < nt; ++t) {
          if (best > thresholds[t] && !matched[t][dets[d].scene][best_j]) {
            tp[t][d] = 1;
            matched[t][dets[d].scene][best_j] = true;
          } else {
            fp[t][d] = 1;
          }
        }
      }
      for (size_t t = 0; t < nt; ++t) {
        std::vector<double> recall(dets.size()), precision(dets.size());
        double ctp = 0, cfp = 0;
        for (size_t d = 0; d < dets.size(); ++d) {
          ctp += tp[t][d];
          cfp += fp[t][d];
          recall[d] = ctp / static_cast<double>(cls.ground_truth);
          precision[d] = ctp / std::max(ctp + cfp, DBL_EPSILON);
        }
        cls.ap[t] = voc_all_point_ap(recall, precision);
        cls.recall[t] = dets.empty() ? 0.0 : recall.back();
      }
    }
    report.classes.push_back(std::move(cls));
  }

  report.mean_ap.assign(nt, std::numeric_limits<double>::quiet_NaN());
  report.mean_recall.assign(nt, std::numeric_limits<double>::quiet_NaN());
  if (!report.classes.empty()) {
    for (size_t t = 0; t < nt; ++t) {
      double ap = 0, rec = 0;
      for (const ClassAp& c : report.classes) ap += c.ap[t], rec += c.recall[t];
      report.mean_ap[t] = ap / report.classes.size();
      report.mean_recall[t] = rec / report.classes.size();
    }
  }
  return report;
}

}  // namespace

Expected<DetectionApReport> evaluate_detection_ap(std::span<const SceneDetections> scenes,
                                                  std::span<const double> iou_thresholds) {
  try {
    return evaluate(scenes, iou_thresholds);
  } catch (const std::bad_alloc&) {
    return Status(StatusCode::kOutOfMemory, "AP: out of memory");
  }
}

}  // namespace ep::eval
