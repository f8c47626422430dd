#include "tools/embodied/bench/recompute.h"

#include <algorithm>
#include <chrono>

#include "embodied/drivers/frame.h"
#include "embodied/session/frame_input.h"

namespace ep::cli {

Expected<std::vector<RecomputeRow>> emulate_recompute(const BenchOptions& o, const drivers::SourceOptions& base,
                                                      vk::Context& ctx, vk::KernelCache& kernels,
                                                      const model::ModelFile& model, perception::DetectorCapacities cap) {
  using Clock = std::chrono::steady_clock;
  std::vector<uint32_t> ks = o.recompute_at;
  std::sort(ks.begin(), ks.end());
  const uint32_t kmax = ks.back();
  cap.window_views = kmax;
  cap.scene_points = uint32_t(std::min<uint64_t>(uint64_t(kmax) * cap.points_per_frame, 0xFFFFFFFFull));
  perception::DetectorOptions dopt;
  EP_ASSIGN_OR_RETURN(int64_t budget, model.get_int("mode.continuous.pts_prune_threshold"));
  dopt.prune_budget = o.prune_budget ? o.prune_budget : static_cast<uint32_t>(budget);
  EP_ASSIGN_OR_RETURN(auto det, perception::Detector::create(ctx, kernels, model, perception::DetectionMode::kMultiview,
                                                               cap, dopt));
  std::vector<RecomputeRow> out;
  for (uint32_t k : ks) {
    drivers::SourceOptions so = base;
    so.max_frames = k;
    EP_ASSIGN_OR_RETURN(auto src, drivers::make_frame_source(o.source.uri, so));
    EP_RETURN_IF_ERROR(src->open(drivers::FrameCapacities{1920, 1080, 1920, 1080, 200000}));
    EP_ASSIGN_OR_RETURN(drivers::Frame frame, drivers::Frame::allocate(src->info().capacities()));
    RecomputeRow row;
    row.frames = k;
    for (uint32_t i = 0; i < k; ++i) {
      Status s = src->next(frame, std::chrono::milliseconds(5000));
      if (s.code() == StatusCode::kUnavailable) {
        return Status::error(StatusCode::kOutOfRange, "the source ended after %u frames (asked for %u)", i, k);
      }
      EP_RETURN_IF_ERROR(s);
      const auto t0 = Clock::now();
      EP_RETURN_IF_ERROR(det->push_frame(session::to_frame_input(frame)));
      row.views_ms += std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    }
    const auto t0 = Clock::now();
    EP_RETURN_IF_ERROR(det->finish());
    row.answer_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    row.total_ms = row.views_ms + row.answer_ms;
    for (const perception::StageTime& t : det->answer().latency) row.answer_stages.push_back({t.name, t.ms});
    row.points = det->answer().points;
    row.voxels = det->answer().voxels;
    row.boxes = det->answer().boxes.size();
    out.push_back(std::move(row));
  }
  return out;
}

}  // namespace ep::cli
