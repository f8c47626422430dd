// embodied bench --task ground: the grounder on the session's frames with every prompt answered
// on each scene state, and the reader of tools/reference/ground.py's answers.
#include <algorithm>
#include <chrono>

#include <nlohmann/json.hpp>

#include "embodied/core/process_memory.h"
#include "embodied/perception/grounder.h"
#include "tools/embodied/bench/frame_feed.h"
#include "tools/embodied/bench/task_benches.h"

namespace ep::cli {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

constexpr uint32_t kTopK = 10;        // boxes per prompt, as embodied run and the reference keep
constexpr size_t kMaxIds = 256;       // the grounder's longest prompt, <s> and </s> included
constexpr size_t kErrorBytes = 256;

class GroundingMeasure : public MeasuredTask {
 public:
  GroundingMeasure(perception::Grounder& gr, const std::vector<std::string>& prompts, bool multiview, uint32_t frames)
      : gr_(gr), prompts_(prompts), multiview_(multiview) {
    const size_t rounds = size_t(frames) + 1;
    stages_.reserve(rounds * prompts.size());
    totals_.reserve(rounds * prompts.size());
    scene_.reserve(rounds);
    answers_.resize(prompts.size());
    for (size_t i = 0; i < prompts.size(); ++i) {
      answers_[i].prompt = prompts[i];
      answers_[i].tokens.reserve(kMaxIds);
      answers_[i].error.reserve(kErrorBytes);
    }
  }
  // Continuous: the scene state, then the prompts (the first frame's round compiles the
  // pipelines and is not measured).
  Status push(const perception::FrameInput& frame, bool first, double pose_ms) override {
    const auto t0 = Clock::now();
    EP_RETURN_IF_ERROR(gr_.push_frame(frame));
    const double ms = ms_since(t0) + pose_ms;
    if (multiview_) return Status::ok();
    if (!first) scene_.push_back(ms);
    return answer_prompts(!first);
  }
  // Multiview: the scene state of the views, a round of the prompts to compile their pipelines,
  // then the measured round.
  Status finish() override {
    const auto t0 = Clock::now();
    EP_RETURN_IF_ERROR(gr_.finish());
    scene_.push_back(ms_since(t0));
    EP_RETURN_IF_ERROR(answer_prompts(false));
    return answer_prompts(true);
  }
  const StageSamples& stages() const { return stages_; }
  const std::vector<double>& totals() const { return totals_; }
  const std::vector<double>& scene_state() const { return scene_; }
  const std::vector<PromptAnswer>& answers() const { return answers_; }

 private:
  // Every prompt on the current scene state; an invalid prompt is answered with its error.
  Status answer_prompts(bool measured) {
    for (size_t i = 0; i < prompts_.size(); ++i) {
      PromptAnswer& a = answers_[i];
      const auto t0 = Clock::now();
      auto r = gr_.ground(prompts_[i]);
      const double ms = ms_since(t0);
      a.tokens.clear();
      a.error.clear();
      a.found = false;
      if (!r) {
        if (r.status().code() != StatusCode::kInvalidArgument) return r.status().with_context("prompt %zu", i);
        const std::string_view m = r.status().message();
        a.error.assign(m.substr(0, std::min(m.size(), kErrorBytes)));
        continue;
      }
      const perception::GroundingResult& g = **r;
      a.tokens.assign(g.tokens.begin(), g.tokens.begin() + std::min(g.tokens.size(), kMaxIds));
      a.found = g.found;
      a.box = g.best.box;
      a.score = g.best.score;
      if (!measured) continue;
      totals_.push_back(ms);
      stages_.add("tokenizer", g.tokenizer_ms);
      stages_.add("text_encoder", g.text_encoder_ms);
      stages_.add("decoder", g.decoder_ms);
      stages_.add("host", g.host_ms);
    }
    return Status::ok();
  }

  perception::Grounder& gr_;
  const std::vector<std::string>& prompts_;
  bool multiview_;
  StageSamples stages_;
  std::vector<double> totals_, scene_;
  std::vector<PromptAnswer> answers_;
};

// ground.py: the scene state (its scene plus the views' image encoding) per answer, each
// prompt's text encoder and decoder and their sum per prompt; the last answer's prompts.
Status read_grounding_line(const nlohmann::json& j, bool measured, ReferenceSamples& samples, ReferenceRun& r) {
  auto g = j.find("grounding");
  if (g == j.end() || !g->is_array()) return Status(StatusCode::kCorruptData, "no grounding");
  r.prompts.clear();
  for (const nlohmann::json& p : *g) {
    PromptAnswer a;
    if (auto t = p.find("prompt"); t != p.end() && t->is_string()) a.prompt = t->get<std::string>();
    if (auto t = p.find("tokens"); t != p.end() && t->is_array()) {
      for (const nlohmann::json& id : *t) a.tokens.push_back(id.is_number() ? id.get<int32_t>() : -1);
    }
    if (auto e = p.find("error"); e != p.end() && e->is_string()) a.error = e->get<std::string>();
    auto box = p.find("box");
    if (box != p.end() && box->is_object()) {
      size_t k = 0;
      for (const char* part : {"center", "size", "euler_zxy"}) {
        auto v = box->find(part);
        if (v == box->end() || !v->is_array() || v->size() != 3) return Status(StatusCode::kCorruptData, "a box without its 9 values");
        for (const nlohmann::json& x : *v) a.box[k++] = x.is_number() ? x.get<float>() : 0.f;
      }
      a.found = true;
      if (auto s = p.find("score"); s != p.end() && s->is_number()) a.score = s->get<float>();
    }
    r.prompts.push_back(std::move(a));
  }
  if (!measured) return Status::ok();
  if (auto lat = j.find("latency_ms"); lat != j.end() && lat->is_object()) {
    double scene = 0;
    for (const char* k : {"scene", "image"}) {
      if (auto v = lat->find(k); v != lat->end() && v->is_number()) scene += v->get<double>();
    }
    add_sample(samples, "scene_state", scene);
  }
  if (auto per = j.find("prompt_latency_ms"); per != j.end() && per->is_array()) {
    for (const nlohmann::json& p : *per) {
      if (!p.is_object() || p.empty()) continue;  // a refused prompt
      double total = 0;
      for (auto it = p.begin(); it != p.end(); ++it) {
        if (!it.value().is_number()) continue;
        add_sample(samples, it.key(), it.value().get<double>());
        total += it.value().get<double>();
      }
      add_sample(samples, "total", total);
    }
  }
  return Status::ok();
}

}  // namespace

Status bench_grounding(const BenchOptions& o, Session& session, const model::ModelFile& model, BenchReport& report) {
  const bool multiview = o.pipeline.multiview();
  perception::GrounderCapacities cap;
  cap.scene = session.capacities;
  cap.top_k = kTopK;
  perception::GrounderOptions opt;
  opt.explicit_points = session.given_points(multiview);
  opt.map_radius = o.pipeline.map_radius;
  opt.full_recompute = o.pipeline.full_recompute;
  opt.fp16_weights = o.fp16_weights;
  const auto t_create = Clock::now();
  auto gr = perception::Grounder::create(*session.ctx, *session.kernels, model,
                                         multiview ? perception::DetectionMode::kMultiview : perception::DetectionMode::kContinuous,
                                         cap, opt);
  if (!gr) return gr.status().with_context("grounder");
  if (multiview) EP_RETURN_IF_ERROR((*gr)->set_scene_points(session.scene_points()).with_context("the source's scene points"));
  report.startup_ms = std::chrono::duration<double, std::milli>(Clock::now() - t_create).count();
  release_freed_heap();
  GroundingMeasure measure(**gr, o.prompts, multiview, o.frames);
  EP_ASSIGN_OR_RETURN(FeedRecord feed, feed_frames(session, measure, o));
  add_feed_figures(feed, report);
  for (size_t i = 0; i < measure.stages().size(); ++i) {
    report.latency.push_back({measure.stages().name(i), summarise(measure.stages().samples(i))});
  }
  report.latency.push_back({"scene_state", summarise(measure.scene_state())});
  report.latency.push_back({"total", summarise(measure.totals())});
  report.device_bytes = (*gr)->device_footprint();
  vk::write_profile_report((*gr)->profile_report(), stderr);  // EP_PROFILE_DISPATCHES
  report.host_arena = (*gr)->host_bytes();
  report.voxels = (*gr)->scene_voxels();
  report.voxel_overflow = (*gr)->counters().voxel_overflow;
  report.visual_tokens = (*gr)->visual_tokens();
  report.prompts = measure.answers();
  return Status::ok();
}

ReferenceCommand grounding_reference(const BenchOptions& o) {
  std::vector<std::string> args = {"--mode", o.pipeline.mode, "--vocab", vocab_dir(o), "--top-k", std::to_string(kTopK)};
  if (!o.pipeline.multiview()) args.insert(args.end(), {"--window", std::to_string(o.pipeline.window)});
  for (const std::string& p : o.prompts) args.insert(args.end(), {"--prompt", p});
  return {"ground.py", std::move(args), read_grounding_line};
}

}  // namespace ep::cli
