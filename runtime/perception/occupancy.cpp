#include "embodied/perception/occupancy.h"

#include "embodied/perception/model_source.h"
#include "embodied/perception/occupancy_impl.h"
#include "embodied/perception/spec_source.h"

namespace ep::perception {
namespace {

Status check_capacities(const OccupancyCapacities& cap) {
  if (!cap.window_views || !cap.points_per_frame || !cap.voxels || !cap.image_width || !cap.image_height ||
      !cap.scene_points) {
    return Status(StatusCode::kInvalidArgument, "occupancy capacities must be positive");
  }
  return Status::ok();
}

std::unique_ptr<OccupancyPredictor::Impl> make_impl(vk::Context& ctx, vk::KernelCache& kernels, OccupancyMode mode,
                                                    const OccupancyCapacities& cap, const OccupancyOptions& opt,
                                                    const OccupancyRules& rules) {
  auto impl = std::make_unique<OccupancyPredictor::Impl>();
  impl->ctx = &ctx;
  impl->kernels = &kernels;
  impl->mode = mode;
  impl->cap = cap;
  impl->opt = opt;
  impl->rules = rules;
  if (mode == OccupancyMode::kMultiview) impl->cap.scene_points = rules.scene_points;
  return impl;
}

}  // namespace

OccupancyPredictor::OccupancyPredictor(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
OccupancyPredictor::~OccupancyPredictor() = default;

const OccupancyResult& OccupancyPredictor::answer() const { return impl_->answer; }
const OccupancyCounters& OccupancyPredictor::counters() const { return impl_->counters; }
const std::vector<std::string>& OccupancyPredictor::class_names() const { return impl_->names; }
const OccupancyGrid& OccupancyPredictor::grid() const { return impl_->rules.grid; }
const vk::Footprint& OccupancyPredictor::device_footprint() const { return impl_->graph->footprint(); }
vk::ProfileReport OccupancyPredictor::profile_report() const { return impl_->graph->profile_report(); }
uint64_t OccupancyPredictor::host_bytes() const { return impl_->arena.total_bytes(); }
double OccupancyPredictor::neck_macs() const { return impl_->macs[2]; }

Expected<std::unique_ptr<OccupancyPredictor>> OccupancyPredictor::create(vk::Context& ctx, vk::KernelCache& kernels,
                                                                          const model::ModelFile& model, OccupancyMode mode,
                                                                          const OccupancyCapacities& cap,
                                                                          const OccupancyOptions& opt) {
  if (model.kind() != model::ModelKind::kOccupancy) {
    return Status(StatusCode::kInvalidArgument, "the model file is not an occupancy model");
  }
  EP_RETURN_IF_ERROR(check_capacities(cap));
  EP_ASSIGN_OR_RETURN(OccupancyRules rules, read_occupancy_rules(model.hyper()));
  auto impl = make_impl(ctx, kernels, mode, cap, opt, rules);
  impl->names = model.class_names();
  ModelTensorSource src(model);
  EP_RETURN_IF_ERROR(impl->build(src, false, nullptr).with_context("planning the occupancy predictor"));
  return std::unique_ptr<OccupancyPredictor>(new OccupancyPredictor(std::move(impl)));
}

Expected<OccupancyPlan> OccupancyPredictor::plan(vk::Context& ctx, vk::KernelCache& kernels, const model::HyperTable& hyper,
                                                 OccupancyMode mode, const OccupancyCapacities& cap,
                                                 const OccupancyOptions& opt) {
  EP_RETURN_IF_ERROR(check_capacities(cap));
  EP_ASSIGN_OR_RETURN(OccupancyRules rules, read_occupancy_rules(hyper));
  EP_ASSIGN_OR_RETURN(SpecTensorSource src, SpecTensorSource::create(model::ModelKind::kOccupancy, hyper));
  auto impl = make_impl(ctx, kernels, mode, cap, opt, rules);
  OccupancyPlan p;
  EP_RETURN_IF_ERROR(impl->build(src, true, &p.memory).with_context("planning the occupancy predictor"));
  p.host_bytes = impl->host_planned;
  for (int i = 0; i < 4; ++i) p.weight_bytes[i] = impl->weight_bytes[i], p.macs[i] = impl->macs[i];
  return p;
}

}  // namespace ep::perception
