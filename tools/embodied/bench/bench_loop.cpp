#include "tools/embodied/bench/bench_loop.h"

#include <chrono>
#include <cstring>

#include "embodied/perception/answer_compare.h"

namespace ep::cli {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

class DetectionMeasure : public MeasuredTask {
 public:
  DetectionMeasure(perception::Detector& det, perception::Detector* full, const session::PoseStage& poses,
                   const BenchOptions& o, LoopRecord& r)
      : det_(det), full_(full), poses_(poses), multiview_(o.pipeline.multiview()), r_(r) {
    r.stages.reserve(o.frames);
    r.totals.reserve(o.frames);
    r.rows.resize(o.per_frame.empty() ? 0 : o.frames);
    if (full) r.full_totals.reserve(o.frames);
  }

  Status push(const perception::FrameInput& frame, bool first, double /*pose_ms*/) override {
    first_ = first;
    full_ms_ = -1;
    same_ = true;
    Status s = det_.push_frame(frame);
    // The pose stage's time is part of the frame's: a stage beside the detector's.
    odometry_stage_ = !poses_.odometry() ? StageSamples::kMaxStages
                      : first            ? r_.stages.index("odometry")
                                         : r_.stages.add("odometry", poses_.last_odometry_ms());
    return s;
  }

  Status compare(const perception::FrameInput& frame) override {
    if (!full_) return Status::ok();
    const auto t0 = Clock::now();
    Status s = full_->push_frame(frame);
    full_ms_ = ms_since(t0);
    same_ = perception::compare_detections(det_.answer(), full_->answer()).same;
    r_.answers_differ += same_ ? 0 : 1;
    if (!first_) r_.full_totals.push_back(full_ms_);
    return s;
  }

  void accepted(bool first, double ms, uint64_t rss_bytes) override {
    FrameRow* row = !multiview_ && r_.row_count < r_.rows.size() ? &r_.rows[r_.row_count++] : nullptr;
    if (row) fill_row(*row, ms, rss_bytes);
    for (const perception::StageTime& t : det_.answer().latency) {
      if (multiview_) break;
      if (!std::strcmp(t.name, "total")) continue;  // the feed's own total includes it
      const size_t i = first ? r_.stages.index(t.name) : r_.stages.add(t.name, t.ms);
      if (row && i < StageSamples::kMaxStages) row->stage_ms[i] = t.ms, row->has_stage[i] = true;
    }
    if (!first && !multiview_) r_.totals.push_back(ms);
  }

  Status finish() override {
    const auto t0 = Clock::now();
    const Status s = det_.finish();
    r_.totals.push_back(ms_since(t0));
    EP_RETURN_IF_ERROR(s);
    for (const perception::StageTime& t : det_.answer().latency) {
      if (std::strcmp(t.name, "total")) r_.stages.add(t.name, t.ms);
    }
    return Status::ok();
  }

 private:
  void fill_row(FrameRow& row, double ms, uint64_t rss_bytes) const {
    const perception::DetectionResult& a = det_.answer();
    row.frame = a.frame;
    row.total_ms = ms;
    row.points = a.points;
    row.voxels = a.voxels;
    row.boxes = static_cast<uint32_t>(a.boxes.size());
    row.head_rows = a.head_rows;
    row.rows_recomputed = a.rows_recomputed;
    row.rows_total = a.rows_total;
    row.voxels_evicted = det_.counters().voxels_evicted;
    row.full_ms = full_ms_;
    row.same_answer = same_;
    row.rss_bytes = rss_bytes;
    if (odometry_stage_ < StageSamples::kMaxStages) {
      row.stage_ms[odometry_stage_] = poses_.last_odometry_ms(), row.has_stage[odometry_stage_] = true;
    }
  }

  perception::Detector& det_;
  perception::Detector* full_;
  const session::PoseStage& poses_;
  bool multiview_;
  LoopRecord& r_;
  bool first_ = true, same_ = true;  // this frame's
  double full_ms_ = -1;
  size_t odometry_stage_ = StageSamples::kMaxStages;
};

}  // namespace

Expected<LoopRecord> run_bench_loop(Session& session, perception::Detector& det, const BenchOptions& o,
                                    perception::Detector* full) {
  LoopRecord r;
  DetectionMeasure measure(det, full, *session.pose_stage, o, r);
  EP_ASSIGN_OR_RETURN(r.feed, feed_frames(session, measure, o));
  return r;
}

}  // namespace ep::cli
