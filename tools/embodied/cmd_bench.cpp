// embodied bench: the footprint benchmark. Runs the capture loop (bench/frame_feed.h) and the
// task (--task detect: the detector, bench/bench_loop.h; occupancy and ground:
// bench/task_benches.h) without output writers and reports per-stage latency (median, p95), host
// RSS (peak, steady), device bytes per memory category, the binary's size, the project's
// allocations after start-up and the driver's allocations per frame (bench/bench_report.h).
// --reference runs the PyTorch reference on the same frames (bench/reference_run.h);
// --recompute-at emulates the official recompute-everything continuous mode (bench/recompute.h).
#include <chrono>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "embodied/core/process_memory.h"
#include "embodied/model/model_file.h"
#include "embodied/perception/detector.h"
#include "tools/embodied/bench/bench_loop.h"
#include "tools/embodied/bench/bench_options.h"
#include "tools/embodied/bench/bench_report.h"
#include "tools/embodied/bench/default_model.h"
#include "tools/embodied/bench/recompute.h"
#include "tools/embodied/bench/reference_run.h"
#include "tools/embodied/bench/task_benches.h"
#include "tools/embodied/command.h"
#include "tools/embodied/session.h"

namespace ep::cli {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

int fail(const char* what, const Status& s) { return cli::fail("bench", what, s); }

// The figures of the loop and of the detector after it, taken before anything else runs.
void add_loop_figures(const BenchOptions& o, const perception::Detector& det, const LoopRecord& loop,
                      std::vector<std::string>* stage_names, BenchReport& r) {
  add_feed_figures(loop.feed, r);
  r.device_bytes = det.device_footprint();
  vk::write_profile_report(det.profile_report(), stderr);  // EP_PROFILE_DISPATCHES
  r.host_arena = det.host_bytes();
  r.last_boxes = det.answer().boxes.size();
  r.voxels = det.answer().voxels;
  r.voxel_overflow = det.counters().voxel_overflow;
  r.voxels_evicted = det.counters().voxels_evicted;
  r.full_recomputes = det.counters().full_recomputes;
  if (o.against_full_recompute) {
    r.full_recompute_total = summarise(loop.full_totals);
    r.answers_differ = loop.answers_differ;
  }
  // The detector's stage names are copied: the detector goes first.
  for (size_t i = 0; i < loop.stages.size(); ++i) stage_names->push_back(loop.stages.name(i));
  for (size_t i = 0; i < loop.stages.size(); ++i) r.latency.push_back({(*stage_names)[i], summarise(loop.stages.samples(i))});
  r.latency.push_back({"total", summarise(loop.totals)});
}

// The detector on the session's frames (with --against-full-recompute its twin), then
// --per-frame and the --recompute-at emulation.
Status bench_detector(const BenchOptions& o, const drivers::SourceOptions& so, Session& session, const model::ModelFile& model,
                      BenchReport& report, Clock::time_point t_begin) {
  perception::DetectorOptions dopt;
  dopt.explicit_points = session.given_points(o.pipeline.multiview());
  dopt.prune_budget = o.prune_budget;
  dopt.map_radius = o.pipeline.map_radius;
  dopt.full_recompute = o.pipeline.full_recompute;
  const perception::DetectionMode dmode =
      o.pipeline.multiview() ? perception::DetectionMode::kMultiview : perception::DetectionMode::kContinuous;
  const auto t_create = Clock::now();
  auto det = perception::Detector::create(*session.ctx, *session.kernels, model, dmode, session.capacities, dopt);
  if (!det) return det.status().with_context("detector");
  if (o.pipeline.multiview()) EP_RETURN_IF_ERROR((*det)->set_scene_points(session.scene_points()).with_context("the source's scene points"));
  report.startup_ms = std::chrono::duration<double, std::milli>(Clock::now() - t_create).count();
  // --against-full-recompute: the same detector recomputing every row, on the same frames.
  std::unique_ptr<perception::Detector> full;
  if (o.against_full_recompute) {
    perception::DetectorOptions fopt = dopt;
    fopt.full_recompute = true;
    auto f = perception::Detector::create(*session.ctx, *session.kernels, model, dmode, session.capacities, fopt);
    if (!f) return f.status().with_context("full-recompute detector");
    full = std::move(f).value();
  }
  release_freed_heap();  // as embodied run does: the start-up's freed heap leaves the resident set

  // --- the loop and our figures --------------------------------------------------------------
  auto loop = run_bench_loop(session, **det, o, full.get());
  if (!loop) return loop.status();
  std::vector<std::string> stage_names;
  add_loop_figures(o, **det, *loop, &stage_names, report);
  report.wall_s = std::chrono::duration<double>(Clock::now() - t_begin).count();
  if (!o.per_frame.empty()) {
    EP_RETURN_IF_ERROR(write_per_frame(o.per_frame, loop->rows, loop->row_count, stage_names).with_context("--per-frame"));
  }
  det->reset();
  full.reset();

  // --- the official recompute-everything continuous mode, emulated -----------------------------
  if (!o.recompute_at.empty()) {
    auto r = emulate_recompute(o, so, *session.ctx, *session.kernels, model, session.capacities);
    if (!r) return r.status().with_context("--recompute-at");
    report.recompute = std::move(r).value();
    for (RecomputeRow& rr : report.recompute) {
      if (rr.frames <= loop->row_count) rr.ours_ms = loop->rows[rr.frames - 1].total_ms;
    }
  }
  return Status::ok();
}

// The share of the cells whose labels agree (0 when the grids differ in size).
double cells_agree(const std::vector<uint8_t>& a, const std::vector<uint8_t>& b) {
  if (a.empty() || a.size() != b.size()) return 0;
  size_t same = 0;
  for (size_t i = 0; i < a.size(); ++i) same += a[i] == b[i];
  return double(same) / double(a.size());
}

}  // namespace

int cmd_bench(int argc, char** argv) {
  CommandLine cl("bench", "The footprint benchmark: latency per stage, memory, allocations after start-up.");
  BenchOptions o;
  add_options(cl, o);
  if (std::optional<int> done = cl.parse(argc, argv)) return *done;
  if (Status s = check_bench_options(o); !s.is_ok()) return cl.refuse(s);
  const auto t_begin = Clock::now();
  if (o.model.empty()) {
    DefaultModel which;
    which.kind = model_kind(o);
    which.width = o.full_width ? "full" : "tiny";
    if (o.task == "ground") which.vocab = vocab_dir(o);
    if (Status s = ensure_default_model(cache_dir(o.cache_dir), which, &o.model, &o.checkpoint); !s.is_ok()) {
      return fail("default model", s);
    }
  }
  if (o.reference && o.checkpoint.empty()) o.checkpoint = fs::path(o.model).replace_extension(".pth").string();
  if (o.reference && !fs::exists(o.checkpoint)) {
    return fail("--reference", Status::error(StatusCode::kNotFound, "no checkpoint '%s' (give --checkpoint)", o.checkpoint.c_str()));
  }
  auto so = source_options(o.source, o.frames);
  if (!so) return fail(nullptr, so.status());
  std::optional<ReferenceInput> ref_input;
  if (o.reference) {
    auto in = prepare_reference_input(o, *so);
    if (!in) return fail("--reference", in.status());
    ref_input = std::move(in).value();
  }

  // --- start-up ------------------------------------------------------------------------------
  auto model = model::ModelFile::open(o.model);
  if (!model) return fail("model", model.status());
  SessionRequest request;
  request.command = "bench";
  request.source = o.source;
  request.pipeline = o.pipeline;
  if (o.pipeline.multiview()) request.pipeline.window = std::max(o.pipeline.window, o.frames);
  request.source_frames = o.frames;
  request.points_per_frame = o.points;
  request.drop_when_live = false;  // every frame is measured
  request.trajectory = o.trajectory;
  auto session = open_session(request);
  if (!session) return fail(nullptr, session.status());

  // --- the task's loop and our figures -------------------------------------------------------
  BenchReport report;
  report.task = o.task;
  report.source = o.source.uri;
  report.model = o.model;
  report.mode = o.pipeline.mode;
  report.fp16_weights = o.fp16_weights;
  report.device = session->ctx->device_name();
  if (o.task == "detect") {
    if (Status s = bench_detector(o, *so, *session, *model, report, t_begin); !s.is_ok()) return fail(nullptr, s);
  } else {
    const Status s = o.task == "occupancy" ? bench_occupancy(o, *session, *model, report)
                                           : bench_grounding(o, *session, *model, report);
    if (!s.is_ok()) return fail(nullptr, s);
    report.wall_s = std::chrono::duration<double>(Clock::now() - t_begin).count();
  }

  // --- the reference -------------------------------------------------------------------------
  if (ref_input) {
    const ReferenceCommand command = o.task == "occupancy" ? occupancy_reference(o)
                                     : o.task == "ground"  ? grounding_reference(o)
                                                           : detect_reference(o);
    auto r = run_reference(o, *ref_input, command);
    if (!r) return fail("reference", r.status());
    report.reference = std::move(r).value();
    if (o.task == "occupancy") report.cells_agree = cells_agree(report.labels, report.reference->last_labels);
  }

  if (!o.json) {
    print_report(report);
    return 0;
  }
  if (Status s = write_json_report(report); !s.is_ok()) return fail("report", s);
  return 0;
}

}  // namespace ep::cli
