#include "tools/embodied/bench/bench_loop.h"

#include <chrono>
#include <cstring>

#include "embodied/core/process_memory.h"
#include "embodied/drivers/capture/capture_thread.h"
#include "embodied/perception/answer_compare.h"
#include "embodied/session/frame_input.h"

namespace ep::cli {
namespace {

using Clock = std::chrono::steady_clock;

// A refused frame (bad input, over capacity) is counted and the loop goes on.
bool refused(const Status& s) {
  return s.code() == StatusCode::kInvalidArgument || s.code() == StatusCode::kCapacityExceeded;
}

}  // namespace

Expected<LoopRecord> run_bench_loop(Session& session, perception::Detector& det, const BenchOptions& o,
                                    perception::Detector* full) {
  const bool multiview = o.pipeline.multiview();
  drivers::FrameQueue& queue = *session.queue;
  vk::Context& ctx = *session.ctx;
  ep::session::PoseStage& poses = *session.pose_stage;
  drivers::CaptureOptions copt;
  copt.max_frames = o.frames;
  drivers::CaptureThread capture(*session.source, queue, session.poses.get(), copt);

  LoopRecord r;
  r.stages.reserve(o.frames);
  r.totals.reserve(o.frames);
  r.rss.reserve(size_t(o.frames) + 1);
  r.rows.resize(o.per_frame.empty() ? 0 : o.frames);
  if (full) r.full_totals.reserve(o.frames);
  ctx.seal();
  if (Status s = capture.start(); !s.is_ok()) {
    ctx.unseal_for_teardown();
    return s.with_context("capture");
  }

  alloc::Counts heap_before;
  vk::CreationCounts vk_before;
  Status loop_status;
  for (;;) {
    drivers::Frame* f = queue.begin_read(std::chrono::milliseconds(200));
    if (!f) {
      if (queue.closed()) break;
      continue;
    }
    if (r.frames == 0) {  // start-up ends here: everything exists, the capture thread runs
      heap_before = alloc::snapshot();
      vk_before = ctx.creation_counts();
    }
    const auto t0 = Clock::now();
    if (Status p = poses.apply(*f); !p.is_ok()) {  // a tracking loss is a refusal, not an error
      queue.end_read();
      loop_status = p.with_context("poses");
      break;
    }
    Status s = det.push_frame(session::to_frame_input(*f));
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    Status used = poses.used(*f, s.is_ok(), s.is_ok() ? nullptr : s.message());
    double full_ms = -1;
    bool same = true;
    if (full && s.is_ok()) {
      const auto t1 = Clock::now();
      s = full->push_frame(session::to_frame_input(*f));
      full_ms = std::chrono::duration<double, std::milli>(Clock::now() - t1).count();
      same = perception::compare_detections(det.answer(), full->answer()).same;
      r.answers_differ += same ? 0 : 1;
      if (r.frames > 0) r.full_totals.push_back(full_ms);
    }
    queue.end_read();
    if (!used.is_ok()) {
      loop_status = used.with_context("--trajectory-out");
      break;
    }
    // The pose stage's time is part of the frame's: a stage beside the detector's.
    const size_t odometry_stage = !poses.odometry()      ? StageSamples::kMaxStages
                                  : r.frames == 0 ? r.stages.index("odometry")
                                                  : r.stages.add("odometry", poses.last_odometry_ms());
    if (!s.is_ok()) {
      if (refused(s)) {
        ++r.refused;
        continue;
      }
      loop_status = s;
      break;
    }
    FrameRow* row = !multiview && r.row_count < r.rows.size() ? &r.rows[r.row_count++] : nullptr;
    if (row) {
      const perception::DetectionResult& a = det.answer();
      row->frame = a.frame;
      row->total_ms = ms;
      row->points = a.points;
      row->voxels = a.voxels;
      row->boxes = static_cast<uint32_t>(a.boxes.size());
      row->head_rows = a.head_rows;
      row->rows_recomputed = a.rows_recomputed;
      row->rows_total = a.rows_total;
      row->voxels_evicted = det.counters().voxels_evicted;
      row->full_ms = full_ms;
      row->same_answer = same;
      if (odometry_stage < StageSamples::kMaxStages) {
        row->stage_ms[odometry_stage] = poses.last_odometry_ms(), row->has_stage[odometry_stage] = true;
      }
    }
    for (const perception::StageTime& t : det.answer().latency) {
      if (multiview) break;
      if (!std::strcmp(t.name, "total")) continue;  // the loop's own total includes it
      const size_t i = r.frames == 0 ? r.stages.index(t.name) : r.stages.add(t.name, t.ms);
      if (row && i < StageSamples::kMaxStages) row->stage_ms[i] = t.ms, row->has_stage[i] = true;
    }
    if (r.frames == 0) {
      r.first_frame_ms = ms;
      release_freed_heap();  // what compiling the pipelines left (as embodied run does)
    } else if (!multiview) {
      r.totals.push_back(ms);
    }
    ++r.frames;
    if (auto m = read_process_memory(); m && r.rss.size() < r.rss.capacity()) {
      r.rss.push_back(m->rss_bytes);
      if (row) row->rss_bytes = m->rss_bytes;
    }
  }
  if (loop_status.is_ok() && multiview && r.frames) {
    const auto t0 = Clock::now();
    loop_status = det.finish();
    r.totals.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    if (loop_status.is_ok()) {
      for (const perception::StageTime& t : det.answer().latency) {
        if (std::strcmp(t.name, "total")) r.stages.add(t.name, t.ms);
      }
    }
  }
  r.heap = alloc::difference(alloc::snapshot(), heap_before);
  const vk::CreationCounts vk_after = ctx.creation_counts();
  r.vulkan_created = (vk_after.objects - vk_before.objects) + (vk_after.allocations - vk_before.allocations) +
                     (vk_after.refused - vk_before.refused);
  capture.request_stop();
  queue.close();
  capture.join();
  ctx.unseal_for_teardown();
  if (!loop_status.is_ok()) return loop_status.with_context("inference");
  if (r.frames == 0) return Status(StatusCode::kUnavailable, "source: the source delivered no frame");
  return r;
}

}  // namespace ep::cli
