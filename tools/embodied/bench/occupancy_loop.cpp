// embodied bench --task occupancy: the predictor on the session's frames, and the reader of
// tools/reference/occupancy.py's answers.
#include <algorithm>
#include <chrono>
#include <cstring>

#include <nlohmann/json.hpp>

#include "embodied/core/process_memory.h"
#include "embodied/perception/occupancy.h"
#include "tools/embodied/bench/frame_feed.h"
#include "tools/embodied/bench/task_benches.h"

namespace ep::cli {
namespace {

using Clock = std::chrono::steady_clock;

class OccupancyMeasure : public MeasuredTask {
 public:
  OccupancyMeasure(perception::OccupancyPredictor& occ, bool multiview, uint32_t frames) : occ_(occ), multiview_(multiview) {
    stages_.reserve(frames);
    totals_.reserve(frames);
  }
  Status push(const perception::FrameInput& frame, bool first, double pose_ms) override {
    const auto t0 = Clock::now();
    EP_RETURN_IF_ERROR(occ_.push_frame(frame));
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count() + pose_ms;
    if (multiview_ || first) return Status::ok();
    totals_.push_back(ms);
    add_stages();
    return Status::ok();
  }
  Status finish() override {
    const auto t0 = Clock::now();
    EP_RETURN_IF_ERROR(occ_.finish());
    totals_.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    add_stages();
    return Status::ok();
  }
  const StageSamples& stages() const { return stages_; }
  const std::vector<double>& totals() const { return totals_; }

 private:
  void add_stages() {
    for (const perception::StageTime& t : occ_.answer().latency) {
      if (std::strcmp(t.name, "total")) stages_.add(t.name, t.ms);
    }
  }
  perception::OccupancyPredictor& occ_;
  bool multiview_;
  StageSamples stages_;
  std::vector<double> totals_;
};

// Standard base64 (the reference's labels_b64) into bytes; false on a character outside it.
bool decode_base64(const std::string& in, std::vector<uint8_t>& out) {
  auto value = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    return c == '+' ? 62 : c == '/' ? 63 : -1;
  };
  out.clear();
  out.reserve(in.size() / 4 * 3);
  uint32_t acc = 0;
  int bits = 0;
  for (char c : in) {
    if (c == '=') break;
    const int v = value(c);
    if (v < 0) return false;
    acc = (acc << 6) | uint32_t(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(uint8_t(acc >> bits));
    }
  }
  return true;
}

// occupancy.py: its stages, and a total that also counts the answer's new view through the
// image encoder (the reference encodes the views before its network, as ours does in the push).
Status read_occupancy_line(const nlohmann::json& j, bool measured, ReferenceSamples& samples, ReferenceRun& r) {
  auto occ = j.find("occupancy");
  if (occ == j.end() || !occ->is_object() || !occ->contains("labels_b64") || !(*occ)["labels_b64"].is_string()) {
    return Status(StatusCode::kCorruptData, "no occupancy.labels_b64");
  }
  if (!decode_base64((*occ)["labels_b64"].get<std::string>(), r.last_labels)) {
    return Status(StatusCode::kCorruptData, "occupancy.labels_b64 is not base64");
  }
  r.last_occupied = uint32_t(std::count_if(r.last_labels.begin(), r.last_labels.end(), [](uint8_t l) { return l != 0; }));
  if (!measured) return Status::ok();
  auto lat = j.find("latency_ms");
  if (lat == j.end() || !lat->is_object()) return Status::ok();
  double total = 0;
  for (auto it = lat->begin(); it != lat->end(); ++it) {
    if (!it.value().is_number()) continue;
    const double ms = it.value().get<double>();
    if (it.key() == "total" || it.key() == "image") total += ms;
    if (it.key() != "total") add_sample(samples, it.key(), ms);
  }
  add_sample(samples, "total", total);
  return Status::ok();
}

}  // namespace

uint32_t occupancy_window(const BenchOptions& o) { return o.pipeline.window_given ? o.pipeline.window : 20; }

Status bench_occupancy(const BenchOptions& o, Session& session, const model::ModelFile& model, BenchReport& report) {
  const bool multiview = o.pipeline.multiview();
  perception::OccupancyCapacities cap;
  cap.window_views = multiview ? std::max(occupancy_window(o), o.frames) : occupancy_window(o);
  if (o.pipeline.voxels) cap.voxels = o.pipeline.voxels;
  else if (multiview) cap.voxels = cap.scene_points;
  if (o.points) cap.points_per_frame = o.points;
  fit_to_source(cap, session.info());
  perception::OccupancyOptions opt;
  opt.explicit_points = session.given_points(multiview);
  opt.recompute_image_volume = o.pipeline.full_recompute;
  opt.fp16_weights = o.fp16_weights;
  const auto t_create = Clock::now();
  auto occ = perception::OccupancyPredictor::create(
      *session.ctx, *session.kernels, model,
      multiview ? perception::OccupancyMode::kMultiview : perception::OccupancyMode::kContinuous, cap, opt);
  if (!occ) return occ.status().with_context("occupancy");
  if (multiview) EP_RETURN_IF_ERROR((*occ)->set_scene_points(session.scene_points()).with_context("the source's scene points"));
  report.startup_ms = std::chrono::duration<double, std::milli>(Clock::now() - t_create).count();
  release_freed_heap();
  OccupancyMeasure measure(**occ, multiview, o.frames);
  EP_ASSIGN_OR_RETURN(FeedRecord feed, feed_frames(session, measure, o));
  add_feed_figures(feed, report);
  for (size_t i = 0; i < measure.stages().size(); ++i) {
    report.latency.push_back({measure.stages().name(i), summarise(measure.stages().samples(i))});
  }
  report.latency.push_back({"total", summarise(measure.totals())});
  const perception::OccupancyResult& a = (*occ)->answer();
  report.device_bytes = (*occ)->device_footprint();
  vk::write_profile_report((*occ)->profile_report(), stderr);  // EP_PROFILE_DISPATCHES
  report.host_arena = (*occ)->host_bytes();
  report.voxels = a.voxels;
  report.voxel_overflow = (*occ)->counters().voxel_overflow;
  report.occupied_cells = a.occupied;
  report.labels.assign(a.labels.begin(), a.labels.end());
  return Status::ok();
}

ReferenceCommand occupancy_reference(const BenchOptions& o) {
  std::vector<std::string> args = {"--mode", o.pipeline.mode};
  if (!o.pipeline.multiview()) args.insert(args.end(), {"--window", std::to_string(occupancy_window(o))});
  return {"occupancy.py", std::move(args), read_occupancy_line};
}

}  // namespace ep::cli
