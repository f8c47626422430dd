// embodied run: the on-robot perception loop. A capture thread reads the source into a
// bounded queue (live cameras drop the oldest frame when inference is slower, recordings and
// synthetic sources wait); the inference thread runs the detector (--task detect) or the
// grounder (--task ground: every --prompt on each scene state) and writes one JSON line per
// answer. SIGINT / SIGTERM stop it cleanly with every output flushed.
#include <chrono>
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "embodied/drivers/capture/capture_thread.h"
#include "embodied/drivers/capture/frame_queue.h"
#include "embodied/drivers/capture/shutdown.h"
#include "embodied/core/alloc_stats.h"
#include "embodied/core/process_memory.h"
#include "embodied/model/model_file.h"
#include "embodied/perception/detection_json.h"
#include "embodied/perception/detector.h"
#include "embodied/perception/grounder.h"
#include "embodied/perception/grounding_json.h"
#include "tools/embodied/box_outputs.h"
#include "tools/embodied/command.h"
#include "tools/embodied/installed_data.h"
#include "embodied/session/frame_input.h"
#include "tools/embodied/run_common.h"
#include "tools/embodied/run_options.h"
#include "tools/embodied/answer_sink.h"
#include "tools/embodied/session.h"
#include "embodied/vk/context.h"
#include "embodied/vk/kernel_cache.h"

namespace ep::cli {
namespace {

using drivers::Frame;

class AnswerWriter {
 public:
  Status open(const std::string& path, const perception::Detector& det, uint32_t max_boxes) {
    EP_RETURN_IF_ERROR(sink_.open(path));
    if (!sink_.enabled()) return Status::ok();
    for (const std::string& n : det.class_names()) names_.push_back(n);
    size_t longest = 8;
    for (const std::string& n : det.class_names()) longest = std::max(longest, n.size());
    buffer_.resize(64 * 1024 + perception::detection_json_bytes_per_box(longest) * max_boxes);
    boxes_.reserve(size_t(max_boxes) * 9);
    labels_.reserve(max_boxes);
    scores_.reserve(max_boxes);
    return Status::ok();
  }
  Status write(const perception::Detector& det, uint64_t dropped_frames, const AnswerExtras& x) {
    if (!sink_.enabled()) return Status::ok();
    const perception::DetectionResult& a = det.answer();
    boxes_.clear();
    labels_.clear();
    scores_.clear();
    for (const perception::DetectionBox& b : a.boxes) {
      boxes_.insert(boxes_.end(), b.box.begin(), b.box.end());
      labels_.push_back(b.label);
      scores_.push_back(b.score);
    }
    perception::StageLatency lat[20];
    size_t nl = 0;
    for (const perception::StageLatency& t : x.latency) lat[nl++] = t;
    for (const perception::StageTime& t : a.latency) {
      if (nl < 20) lat[nl++] = {t.name, t.ms};
    }
    const perception::DetectorCounters& c = det.counters();
    perception::NamedCounter extra[16] = {{"frames_without_depth", c.frames_without_depth},
                                          {"points", a.points},
                                          {"voxels", a.voxels},
                                          {"rows_recomputed", a.rows_recomputed},
                                          {"rows_total", a.rows_total},
                                          {"voxels_evicted", c.voxels_evicted},
                                          {"full_recomputes", c.full_recomputes}};
    size_t ne = 7;
    for (const perception::NamedCounter& n : x.counters)
      if (ne < 16) extra[ne++] = n;
    perception::DetectionAnswer j;
    j.frame = a.frame;
    if (a.has_timestamp) j.timestamp = a.timestamp;
    j.boxes = boxes_;
    j.labels = labels_;
    j.scores = scores_;
    j.class_names = names_;
    j.latency_ms = std::span<const perception::StageLatency>(lat, nl);
    j.host_bytes = det.host_bytes();
    j.device_bytes = det.device_footprint().total();
    j.dropped_frames = dropped_frames;
    j.refused_frames = c.refused_frames;
    j.voxel_overflow = c.voxel_overflow;
    j.dropped_boxes = a.dropped_boxes;
    j.extra_counters = std::span<const perception::NamedCounter>(extra, ne);
    j.extra_members = x.members;
    EP_ASSIGN_OR_RETURN(size_t n, perception::write_detection_json_line(j, buffer_));
    return sink_.write(std::string_view(buffer_.data(), n));
  }

 private:
  AnswerSink sink_;
  std::vector<std::string_view> names_;
  std::vector<char> buffer_;
  std::vector<float> boxes_, scores_;
  std::vector<uint32_t> labels_;
};


class DetectTask : public Task {
 public:
  explicit DetectTask(std::unique_ptr<perception::Detector> det) : det_(std::move(det)) {}
  Status open(const std::string& out, uint32_t max_boxes) { return writer_.open(out, *det_, max_boxes); }
  Status open_box_outputs(const OutputArgs& o, const perception::DetectorCapacities& cap) {
    return box_outputs_.open(o.overlay, o.top_down, o.ply, cap.image_width, cap.image_height, cap.voxels, cap.max_boxes);
  }
  Status write_outputs(const perception::FrameInput* colour) override {
    if (!box_outputs_.enabled()) return Status::ok();
    std::span<const float> pts;
    if (box_outputs_.wants_points()) {
      EP_ASSIGN_OR_RETURN(uint32_t n, det_->copy_voxel_points(box_outputs_.point_buffer()));
      pts = box_outputs_.point_buffer().subspan(0, size_t(n) * 3);
    }
    return box_outputs_.write(det_->answer().frame, colour, det_->answer(), det_->class_names(), pts);
  }
  Status push(const perception::FrameInput& f) override { return det_->push_frame(f); }
  Status finish() override { return det_->finish(); }
  Status set_scene_points(std::span<const float> xyz) override { return det_->set_scene_points(xyz); }
  Status write(uint64_t dropped, const AnswerExtras& x) override { return writer_.write(*det_, dropped, x); }
  Status dump(const std::string& dir) override { return det_->write_dump(dir); }
  void describe_answer(std::span<char> out) const override {
    std::snprintf(out.data(), out.size(), "%zu boxes, %u voxels", det_->answer().boxes.size(), det_->answer().voxels);
  }
  uint64_t refused_frames() const override { return det_->counters().refused_frames; }
  uint64_t device_bytes() const override { return det_->device_footprint().total(); }
  vk::ProfileReport profile_report() const override { return det_->profile_report(); }
  uint64_t host_bytes() const override { return det_->host_bytes(); }

 private:
  std::unique_ptr<perception::Detector> det_;
  AnswerWriter writer_;
  BoxOutputs box_outputs_;
};

// Grounding: after each scene state, every prompt; one line with the `grounding` member.
class GroundTask : public Task {
 public:
  GroundTask(std::unique_ptr<perception::Grounder> gr, std::vector<std::string> prompts, uint32_t top_k)
      : gr_(std::move(gr)), prompts_(std::move(prompts)) {
    size_t longest = 0, total = 0;
    for (const std::string& p : prompts_) longest = std::max(longest, p.size()), total += p.size();
    scratch_.resize(3 * std::max<size_t>(longest, 256) + 64);
    member_.resize(prompts_.size() * perception::grounding_json_bytes(longest, 256, top_k) + 64);
    line_.resize(member_.size() + 64 * 1024);
    answers_.resize(prompts_.size());
    results_.resize(prompts_.size());
    errors_.resize(prompts_.size());
    for (std::string& e : errors_) e.reserve(256);
    tokens_.resize(prompts_.size());
    next_.resize(prompts_.size());
    for (auto& n : next_) n.reserve(top_k);
    (void)total;
  }
  Status open(const std::string& path) { return sink_.open(path); }
  Status push(const perception::FrameInput& f) override { return gr_->push_frame(f); }
  Status finish() override { return gr_->finish(); }
  Status set_scene_points(std::span<const float> xyz) override { return gr_->set_scene_points(xyz); }
  Status write(uint64_t dropped, const AnswerExtras& x) override {
    // Every prompt on the current scene state: an error answers that prompt only.
    for (size_t i = 0; i < prompts_.size(); ++i) {
      answers_[i].prompt = prompts_[i];
      answers_[i].result = nullptr;
      auto r = gr_->ground(prompts_[i]);
      if (r) {
        results_[i] = **r;  // copied: the next ground() reuses the result's storage
        copy_spans(i);
        answers_[i].result = &results_[i];
      } else {
        errors_[i].assign(r.status().message());
        answers_[i].error = errors_[i];
      }
    }
    if (!sink_.enabled()) return Status::ok();
    EP_ASSIGN_OR_RETURN(size_t n, perception::write_grounding_json(answers_, scratch_, member_));
    perception::JsonMember members[4] = {{"grounding", std::string_view(member_.data(), n)}};
    size_t nm = 1;
    for (const perception::JsonMember& m : x.members)
      if (nm < 4) members[nm++] = m;
    perception::StageLatency lat[24];
    size_t nl = 0;
    for (const perception::StageLatency& t : x.latency) lat[nl++] = t;
    for (const perception::StageTime& t : gr_->scene_latency()) {
      if (nl < 24) lat[nl++] = {t.name, t.ms};
    }
    const perception::DetectorCounters& c = gr_->counters();
    perception::NamedCounter extra[16] = {{"frames_without_depth", c.frames_without_depth},
                                          {"points", gr_->scene_points()},
                                          {"voxels", gr_->scene_voxels()},
                                          {"visual_tokens", gr_->visual_tokens()},
                                          {"rows_recomputed", gr_->scene_rows_recomputed()},
                                          {"rows_total", gr_->scene_rows_total()},
                                          {"voxels_evicted", c.voxels_evicted},
                                          {"full_recomputes", c.full_recomputes}};
    size_t ne = 8;
    for (const perception::NamedCounter& k : x.counters)
      if (ne < 16) extra[ne++] = k;
    perception::DetectionAnswer j;
    j.frame = gr_->scene_frame();
    if (gr_->scene_has_timestamp()) j.timestamp = gr_->scene_timestamp();
    j.latency_ms = std::span<const perception::StageLatency>(lat, nl);
    j.host_bytes = gr_->host_bytes();
    j.device_bytes = gr_->device_footprint().total();
    j.dropped_frames = dropped;
    j.refused_frames = c.refused_frames;
    j.voxel_overflow = c.voxel_overflow;
    j.extra_counters = std::span<const perception::NamedCounter>(extra, ne);
    j.extra_members = std::span<const perception::JsonMember>(members, nm);
    EP_ASSIGN_OR_RETURN(size_t len, perception::write_detection_json_line(j, line_));
    return sink_.write(std::string_view(line_.data(), len));
  }
  Status dump(const std::string& dir) override { return gr_->write_dump(dir); }
  void describe_answer(std::span<char> out) const override {
    std::snprintf(out.data(), out.size(), "%zu prompts, %u visual tokens, %u voxels", prompts_.size(),
                  gr_->visual_tokens(), gr_->scene_voxels());
  }
  uint64_t refused_frames() const override { return gr_->counters().refused_frames; }
  uint64_t device_bytes() const override { return gr_->device_footprint().total(); }
  vk::ProfileReport profile_report() const override { return gr_->profile_report(); }
  uint64_t host_bytes() const override { return gr_->host_bytes(); }

 private:
  // A result's spans point into the grounder's buffers: keep copies per prompt.
  void copy_spans(size_t i) {
    auto& t = tokens_[i];
    auto& n = next_[i];
    const perception::GroundingResult& r = results_[i];
    std::copy(r.tokens.begin(), r.tokens.end(), t.begin());
    n.assign(r.next.begin(), r.next.end());
    results_[i].tokens = std::span<const int32_t>(t.data(), r.tokens.size());
    results_[i].next = std::span<const perception::GroundingBox>(n.data(), n.size());
  }

  std::unique_ptr<perception::Grounder> gr_;
  std::vector<std::string> prompts_;
  std::vector<perception::GroundingPromptAnswer> answers_;
  std::vector<perception::GroundingResult> results_;
  std::vector<std::string> errors_;
  std::vector<std::array<int32_t, 256>> tokens_;
  std::vector<std::vector<perception::GroundingBox>> next_;
  std::vector<char> scratch_, member_, line_;
  AnswerSink sink_;
};

int fail(const char* what, const Status& s) { return cli::fail("run", what, s); }

}  // namespace

int cmd_run(int argc, char** argv) {
  CommandLine cl("run", "The perception loop on a source: one JSON answer per frame (continuous) or per source (multiview).");
  RunOptions o;
  add_options(cl, o);
  if (std::optional<int> done = cl.parse(argc, argv)) return *done;
  if (o.model.empty() && o.task.task == "detect") o.model = installed_demo_model();
  if (o.model.empty()) return cl.refuse(Status(StatusCode::kInvalidArgument, "--model is required"));
  if (Status s = check_run_options(o); !s.is_ok()) return cl.refuse(s);
  if (o.task.task == "occupancy" && o.task.plan) return print_occupancy_plan(o);
  auto model = model::ModelFile::open(o.model);
  if (!model) return fail("model", model.status());

  SessionRequest request;
  request.command = "run";
  request.source = o.source;
  request.pipeline = o.pipeline;
  request.max_boxes = o.task.max_boxes;
  // A recording plays no more than the loop takes; the synthetic room is made that long.
  if (o.loop.max_frames > 0) request.source_frames = o.loop.max_frames * int64_t(o.loop.every);
  request.trajectory = o.trajectory;
  auto session = open_session(request);
  if (!session) return fail(nullptr, session.status());
  vk::Context& ctx = *session->ctx;
  vk::KernelCache& kernels = *session->kernels;
  drivers::FrameQueue& queue = *session->queue;
  ep::session::PoseStage& pose_stage = *session->pose_stage;
  PoseStageExtras extras;
  const drivers::SourceInfo& info = session->info();
  const perception::DetectorCapacities& cap = session->capacities;
  const bool multiview = o.pipeline.multiview();
  const TaskArgs& t = o.task;
  std::unique_ptr<Task> task;
  const perception::DetectionMode dmode = multiview ? perception::DetectionMode::kMultiview : perception::DetectionMode::kContinuous;
  if (t.task == "occupancy") {
    auto made = make_occupancy_task(o, ctx, kernels, *model, info, session->given_points(multiview));
    if (!made) return fail("occupancy", made.status());
    task = std::move(made).value();
  } else if (t.task == "ground") {
    perception::GrounderCapacities gcap;
    gcap.scene = cap;
    gcap.top_k = t.top_k;
    perception::GrounderOptions gopt;
    gopt.explicit_points = session->given_points(multiview);
    gopt.fp16_weights = t.fp16_weights;
    gopt.dump = !o.output.dump.empty();
    gopt.map_radius = o.pipeline.map_radius;
    gopt.full_recompute = o.pipeline.full_recompute;
    auto gr = perception::Grounder::create(ctx, kernels, *model, dmode, gcap, gopt);
    if (!gr) return fail("grounder", gr.status());
    auto g = std::make_unique<GroundTask>(std::move(gr).value(), t.prompts, t.top_k);
    if (Status s = g->open(o.output.out); !s.is_ok()) return fail("output", s);
    task = std::move(g);
  } else {
    perception::DetectorOptions dopt;
    dopt.explicit_points = session->given_points(multiview);
    dopt.keep_pitch_roll = t.keep_pitch_roll;
    dopt.max_output_boxes = t.max_boxes;
    dopt.dump = !o.output.dump.empty();
    dopt.map_radius = o.pipeline.map_radius;
    dopt.full_recompute = o.pipeline.full_recompute;
    auto det = perception::Detector::create(ctx, kernels, *model, dmode, cap, dopt);
    if (!det) return fail("detector", det.status());
    auto d = std::make_unique<DetectTask>(std::move(det).value());
    if (Status s = d->open(o.output.out, t.max_boxes); !s.is_ok()) return fail("output", s);
    if (Status s = d->open_box_outputs(o.output, cap); !s.is_ok()) return fail("outputs", s);
    task = std::move(d);
  }

  // Multi-view: a manifest's scene points are the network's input, as given (too many: refused here).
  if (multiview) {
    if (Status s = task->set_scene_points(session->scene_points()); !s.is_ok()) return fail("the source's scene points", s);
  }

  // The start-up's freed heap (packed weights, parsing) leaves the resident set.
  release_freed_heap();
  drivers::CaptureOptions copt;
  copt.max_frames = o.loop.max_frames;
  copt.every = o.loop.every;
  drivers::CaptureThread capture(*session->source, queue, session->poses.get(), copt);
  drivers::install_shutdown_handlers();
  if (Status s = capture.start(); !s.is_ok()) return fail("capture", s);
  if (!o.output.quiet) {
    const std::string scene = info.scene_name.empty() ? std::string() : " (scene " + info.scene_name + ")";
    std::fprintf(stderr, "embodied run: %s%s on %s, %s mode, device %s\n", o.source.uri.c_str(), scene.c_str(),
                 info.kind.c_str(), o.pipeline.mode.c_str(), ctx.device_name().c_str());
  }

  int exit_code = 0;
  uint64_t answers = 0, frames = 0;
  const auto t_start = std::chrono::steady_clock::now();
  for (;;) {
    if (drivers::shutdown_requested()) break;
    Frame* f = queue.begin_read(std::chrono::milliseconds(200));
    if (!f) {
      if (queue.closed()) break;
      continue;
    }
    ++frames;
    const auto t_frame = std::chrono::steady_clock::now();
    if (Status p = pose_stage.apply(*f); !p.is_ok()) {
      queue.end_read();
      exit_code = fail("poses", p);
      break;
    }
    if (!o.output.quiet) print_world_fix(pose_stage, "run");
    const perception::FrameInput input = session::to_frame_input(*f);
    Status s = task->push(input);
    if (Status tr = pose_stage.used(*f, s.is_ok(), s.is_ok() ? nullptr : s.message()); !tr.is_ok()) {
      queue.end_read();
      exit_code = fail("--trajectory-out", tr);
      break;
    }
    const int64_t index = static_cast<int64_t>(f->index);
    if (s.is_ok() && !multiview) {
      if (Status b = task->write_outputs(&input); !b.is_ok()) {
        queue.end_read();
        exit_code = fail("overlay/ply", b);
        break;
      }
    }
    queue.end_read();
    if (!s.is_ok()) {
      if (s.code() == StatusCode::kInvalidArgument || s.code() == StatusCode::kCapacityExceeded) {
        std::fprintf(stderr, "embodied run: %s\n", s.message());  // refused, counted; the loop goes on
        continue;
      }
      exit_code = fail("inference", s);
      break;
    }
    if (!multiview) {
      if (Status w = task->write(queue.stats().dropped, extras.make(pose_stage)); !w.is_ok()) {
        exit_code = fail("output", w);
        break;
      }
      // Pipelines compile at their first dispatch; what that left on the heap, and the
      // compiler's code pages, go once.
      if (++answers == 1) {
        release_freed_heap();
        release_compiler_code();
      }
      if (!o.output.dump.empty()) {
        if (Status d = task->dump(frame_dir(o.output.dump, index)); !d.is_ok()) {
          exit_code = fail("dump", d);
          break;
        }
      }
    }
    if (!o.output.quiet) {
      StatusLine line;
      line.frame = index;
      line.view_only = multiview;
      line.latency_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_frame).count();
      line.frames = frames;
      line.dropped = queue.stats().dropped;
      line.refused = task->refused_frames();
      line.device_bytes = task->device_bytes();
      if (auto m = read_process_memory(); m) line.rss_bytes = m->rss_bytes;
      print_status_line(*task, line);
    }
  }
  capture.request_stop();
  queue.close();
  capture.join();
  // Multi-view answers once, at the end of the views; a SIGINT / SIGTERM ends the views early
  // and the answer is on those taken so far.
  if (exit_code == 0 && multiview && frames > task->refused_frames()) {
    if (Status s = task->finish(); !s.is_ok()) {
      exit_code = fail("multi-view answer", s);
    } else if (Status w = task->write(queue.stats().dropped, extras.make(pose_stage)); !w.is_ok()) {
      exit_code = fail("output", w);
    } else {
      ++answers;
      if (!o.output.dump.empty()) {
        if (Status d = task->dump(o.output.dump); !d.is_ok()) exit_code = fail("dump", d);
      }
      if (Status b = task->write_outputs(nullptr); !b.is_ok()) exit_code = fail("ply", b);
    }
  }
  if (exit_code == 0 && capture.end_status().code() != StatusCode::kOk &&
      capture.end_status().code() != StatusCode::kUnavailable) {
    exit_code = fail("source", capture.end_status());
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  if (!o.output.quiet) {
    std::fprintf(stderr,
                 "embodied run: %" PRIu64 " frames, %" PRIu64 " answers, %" PRIu64 " refused, %" PRIu64
                 " dropped, %" PRIu64 " unreadable, %.1f s; device memory %.1f MiB, host arena %.1f MiB\n",
                 frames, answers, task->refused_frames(), queue.stats().dropped, capture.stats().corrupt, secs,
                 double(task->device_bytes()) / (1 << 20), double(task->host_bytes()) / (1 << 20));
    if (const odometry::Tracker* tr = pose_stage.tracker()) {
      const odometry::TrackerCounters& c = tr->counters();
      std::fprintf(stderr,
                   "embodied run: odometry: %" PRIu64 " frames tracked, %" PRIu64 " lost, %" PRIu64
                   " model restarts; device memory %.1f MiB\n",
                   c.tracked, c.lost, c.resets, double(pose_stage.device_bytes()) / (1 << 20));
    }
  }
  vk::write_profile_report(task->profile_report(), stderr);
  return exit_code;
}

}  // namespace ep::cli
