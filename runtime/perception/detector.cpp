#include "embodied/perception/detector.h"

#include <algorithm>
#include <cstring>

#include "embodied/core/log.h"
#include "embodied/perception/detector_impl.h"
#include "embodied/perception/model_source.h"

namespace ep::perception {

Detector::Detector(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Detector::~Detector() = default;

const DetectionResult& Detector::answer() const { return impl_->answer; }
const DetectorCounters& Detector::counters() const { return impl_->scene.counters(); }
const std::vector<std::string>& Detector::class_names() const { return impl_->names; }
const vk::Footprint& Detector::device_footprint() const { return impl_->graph->footprint(); }
vk::ProfileReport Detector::profile_report() const { return impl_->graph->profile_report(); }
uint64_t Detector::host_bytes() const { return impl_->arena.total_bytes(); }

Expected<std::unique_ptr<Detector>> Detector::create(vk::Context& ctx, vk::KernelCache& kernels,
                                                      const model::ModelFile& model, DetectionMode mode,
                                                      const DetectorCapacities& cap, const DetectorOptions& opt) {
  if (model.kind() != model::ModelKind::kDetection) {
    return Status(StatusCode::kInvalidArgument, "the model file is not a detection model");
  }
  if (!cap.window_views || !cap.points_per_frame || !cap.voxels || !cap.image_width || !cap.image_height) {
    return Status(StatusCode::kInvalidArgument, "detector capacities must be positive");
  }
  auto impl = std::make_unique<Impl>();
  Impl& d = *impl;
  d.ctx = &ctx;
  d.mode = mode;
  d.cap = cap;
  d.opt = opt;
  d.names = model.class_names();
  EP_ASSIGN_OR_RETURN(d.voxel_size, hyper_float_or(model, "voxel_size", 0.01f));
  EP_ASSIGN_OR_RETURN(int64_t classes, model.get_int("num_classes"));
  d.classes = static_cast<uint32_t>(classes);
  EP_ASSIGN_OR_RETURN(int64_t nms_pre, model.get_int("test.nms_pre"));
  d.nms_pre = static_cast<uint32_t>(nms_pre);
  EP_ASSIGN_OR_RETURN(double iou, model.get_float("test.iou_thr"));
  d.iou_thr = iou;
  EP_ASSIGN_OR_RETURN(d.score_thr, hyper_float_or(model, "test.score_thr", 0.01f));
  const char* budget_key = mode == DetectionMode::kMultiview ? "mode.multiview.pts_prune_threshold"
                                                             : "mode.continuous.pts_prune_threshold";
  EP_ASSIGN_OR_RETURN(int64_t budget, model.get_int(budget_key));
  d.prune_budget = opt.prune_budget ? opt.prune_budget : static_cast<uint32_t>(budget);
  d.scene_options.mode = mode;
  d.scene_options.cap = cap;
  d.scene_options.explicit_points = opt.explicit_points;
  d.scene_options.dump = opt.dump;
  d.scene_options.map_radius = opt.map_radius;
  d.scene_options.full_recompute = opt.full_recompute;
  EP_RETURN_IF_ERROR(scene_options_from_model(model, &d.scene_options));
  d.kernels = &kernels;
  EP_RETURN_IF_ERROR(d.build(model).with_context("planning the detector"));
  return std::unique_ptr<Detector>(new Detector(std::move(impl)));
}

}  // namespace ep::perception
