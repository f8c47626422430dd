// embodied bench: the footprint benchmark. Runs the capture loop and the detector without output
// writers and reports per-stage latency (median, p95), host RSS (peak, steady), device bytes per
// memory category, the binary's size, the project's allocations after start-up (heap through the
// interposers, Vulkan creations through the context, which is sealed after start-up) and the
// driver's allocations per frame. --reference runs the PyTorch reference on the same frames.
//
// Start-up ends when the first frame is in the queue: everything (model, detector, queue,
// capture thread, statistics buffers) exists then, and every later allocation is counted.
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "embodied/drivers/capture/capture_thread.h"
#include "embodied/drivers/capture/frame_queue.h"
#include "embodied/core/alloc_stats.h"
#include "embodied/core/process_memory.h"
#include "embodied/io/json_writer.h"
#include "embodied/model/model_file.h"
#include "embodied/perception/detector.h"
#include "embodied/drivers/recorded/manifest_writer.h"
#include "embodied/drivers/source_factory.h"
#include "tools/embodied/command.h"
#include "embodied/session/frame_input.h"
#include "embodied/session/pose_stage.h"
#include "tools/embodied/run_common.h"
#include "embodied/vk/context.h"
#include "embodied/vk/kernel_cache.h"

extern char** environ;

namespace ep::cli {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct BenchOptions {
  std::string model;       // "" = the generated tiny model
  std::string checkpoint;  // the reference's checkpoint; "" = the model's .pth sibling
  std::string source = "synthetic:";
  std::string cache_dir;
  std::string mode = "continuous";
  uint32_t frames = 20;
  uint32_t window = 50;
  uint32_t points = 0;  // 0 = the detector's default budget
  uint32_t voxels = 0;  // 0 = the mode's default
  uint32_t prune_budget = 0;  // 0 = the model's budget for the mode
  uint32_t reference_threads = 0;  // 0 = one per core
  std::string per_frame;            // JSON lines, one per frame: latency by stage, points, voxels
  std::string poses;                // "odometry": the pose stage tracks every frame (its latency beside the others)
  std::vector<uint32_t> recompute_at;  // frame counts at which to emulate recompute-everything
  bool json = false;
  bool reference = false;
};

void usage() {
  std::fprintf(stderr,
               "usage: embodied bench [--model FILE] [--source SOURCE] [--frames N] [--json] [--reference]\n"
               "                      [--checkpoint X.pth] [--mode continuous|multiview] [--window N] [--points N]\n"
               "                      [--voxels N] [--cache-dir DIR] [--reference-threads N] [--per-frame FILE.jsonl]\n"
               "                      [--recompute-at K1,K2,...] [--prune-budget N] [--poses odometry]\n"
               "  Runs the loop without output writers: latency per stage (median, p95), host RSS (peak, steady),\n"
               "  device bytes per category, binary size, allocations after start-up, driver allocations per frame.\n"
               "  Without --model, a seeded random tiny detection model is generated into the cache directory\n"
               "  (--cache-dir, else $EP_CACHE_DIR, $XDG_CACHE_HOME/embodied-perceptron, ~/.cache/embodied-perceptron).\n"
               "  --reference also runs tools/reference/detect.py on the same frames (needs the model's checkpoint:\n"
               "  --checkpoint, or FILE.pth beside FILE) and prints both side by side.\n"
               "  --per-frame: one JSON line per frame (latency by stage, points, voxels).\n"
               "  --recompute-at: after the loop, emulate the official recompute-everything continuous mode at\n"
               "  these frame counts (a multi-view answer over frames 0..k-1: every image re-encoded, all points,\n"
               "  the continuous pruning budget) and report its cost beside ours at frame k.\n"
               "  --prune-budget: the head's pruning budget instead of the model's (soak runs at tiny widths).\n"
               "  --poses odometry: poses from the depth frames (on the device), its latency as stage \"odometry\".\n"
               "  --json: one JSON object on stdout.\n");
}

bool parse_u32(const char* s, uint32_t* out) {
  char* end = nullptr;
  const unsigned long long v = std::strtoull(s, &end, 10);
  if (!*s || *end || v > 0xFFFFFFFFull) return false;
  *out = static_cast<uint32_t>(v);
  return true;
}

Status parse(int argc, char** argv, BenchOptions* o, bool* help) {
  *help = false;
  for (int i = 1; i < argc; ++i) {
    const char* a = argv[i];
    if (!std::strcmp(a, "--help") || !std::strcmp(a, "-h")) {
      *help = true;
      return Status::ok();
    }
    if (!std::strcmp(a, "--json")) {
      o->json = true;
      continue;
    }
    if (!std::strcmp(a, "--reference")) {
      o->reference = true;
      continue;
    }
    if (i + 1 >= argc) return Status::error(StatusCode::kInvalidArgument, "%s needs a value", a);
    const char* v = argv[++i];
    if (!std::strcmp(a, "--model")) o->model = v;
    else if (!std::strcmp(a, "--checkpoint")) o->checkpoint = v;
    else if (!std::strcmp(a, "--source")) o->source = v;
    else if (!std::strcmp(a, "--cache-dir")) o->cache_dir = v;
    else if (!std::strcmp(a, "--mode")) o->mode = v;
    else if (!std::strcmp(a, "--per-frame")) o->per_frame = v;
    else if (!std::strcmp(a, "--poses")) o->poses = v;
    else if (!std::strcmp(a, "--recompute-at")) {
      for (const char* p = v; *p;) {
        char* end = nullptr;
        const unsigned long k = std::strtoul(p, &end, 10);
        if (end == p || k == 0 || k > 100000 || (*end && *end != ',')) {
          return Status::error(StatusCode::kInvalidArgument, "--recompute-at: '%s' is not a list of frame counts", v);
        }
        o->recompute_at.push_back(uint32_t(k));
        p = *end ? end + 1 : end;
      }
    }
    else if (!std::strcmp(a, "--frames") || !std::strcmp(a, "--window") || !std::strcmp(a, "--points") ||
             !std::strcmp(a, "--voxels") || !std::strcmp(a, "--reference-threads") || !std::strcmp(a, "--prune-budget")) {
      uint32_t n;
      if (!parse_u32(v, &n) || n == 0) return Status::error(StatusCode::kInvalidArgument, "%s: '%s' is not a positive count", a, v);
      if (!std::strcmp(a, "--frames")) o->frames = n;
      else if (!std::strcmp(a, "--window")) o->window = n;
      else if (!std::strcmp(a, "--points")) o->points = n;
      else if (!std::strcmp(a, "--voxels")) o->voxels = n;
      else if (!std::strcmp(a, "--prune-budget")) o->prune_budget = n;
      else o->reference_threads = n;
    } else {
      return Status::error(StatusCode::kInvalidArgument, "unknown option '%s'", a);
    }
  }
  if (o->mode != "continuous" && o->mode != "multiview") {
    return Status::error(StatusCode::kInvalidArgument, "--mode must be continuous or multiview, not '%s'", o->mode.c_str());
  }
  if (!o->poses.empty() && o->poses != "odometry") {
    return Status::error(StatusCode::kInvalidArgument, "--poses: only 'odometry' is benchmarked, not '%s'", o->poses.c_str());
  }
  return Status::ok();
}

// --- helpers around the run ------------------------------------------------------------------

std::string source_dir() {
  if (const char* e = std::getenv("EP_SOURCE_DIR"); e && *e) return e;
#ifdef EP_PROJECT_SOURCE_DIR
  return EP_PROJECT_SOURCE_DIR;
#else
  return ".";
#endif
}

std::string cache_dir(const BenchOptions& o) {
  if (!o.cache_dir.empty()) return o.cache_dir;
  if (const char* e = std::getenv("EP_CACHE_DIR"); e && *e) return e;
  if (const char* e = std::getenv("XDG_CACHE_HOME"); e && *e) return std::string(e) + "/embodied-perceptron";
  if (const char* e = std::getenv("HOME"); e && *e) return std::string(e) + "/.cache/embodied-perceptron";
  return ".embodied-cache";
}

// Runs argv (no shell) with its stdout sent to our stderr, so --json keeps stdout clean.
Expected<int> run_process(const std::vector<std::string>& args) {
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, STDERR_FILENO, STDOUT_FILENO);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) return Status::error(StatusCode::kIoError, "cannot start '%s': %s", argv[0], std::strerror(rc));
  int status = 0;
  if (waitpid(pid, &status, 0) < 0) return Status::error(StatusCode::kIoError, "waiting for '%s' failed", argv[0]);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
}

Status run_checked(const std::vector<std::string>& args, const char* what) {
  EP_ASSIGN_OR_RETURN(int rc, run_process(args));
  if (rc != 0) return Status::error(StatusCode::kInternal, "%s failed (exit status %d)", what, rc);
  return Status::ok();
}

// The generated default: a seeded random tiny detection model (as tools/demo.sh makes it).
Status ensure_default_model(const std::string& dir, std::string* model, std::string* checkpoint) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return Status::error(StatusCode::kIoError, "cannot create the cache directory '%s'", dir.c_str());
  const std::string base = dir + "/tiny-detection-seed1";
  *model = base + ".epm";
  *checkpoint = base + ".pth";
  if (fs::exists(*model) && fs::exists(*checkpoint)) return Status::ok();
  const std::string tools = source_dir() + "/tools";
  const std::string tmp = base + ".tmp" + std::to_string(::getpid());
  EP_RETURN_IF_ERROR(run_checked({"/usr/bin/python3", tools + "/make_random_checkpoint.py", "--kind", "detection", "--width",
                                  "tiny", "--seed", "1", "--out", tmp + ".pth"},
                                 "tools/make_random_checkpoint.py"));
  EP_RETURN_IF_ERROR(run_checked({"/usr/bin/python3", tools + "/convert_checkpoint.py", "--kind", "detection", "--checkpoint",
                                  tmp + ".pth", "--out", tmp + ".epm"},
                                 "tools/convert_checkpoint.py"));
  fs::rename(tmp + ".pth", *checkpoint, ec);  // atomic: concurrent benches see whole files
  if (!ec) fs::rename(tmp + ".epm", *model, ec);
  if (ec) return Status::error(StatusCode::kIoError, "cannot move the generated model into '%s'", dir.c_str());
  return Status::ok();
}

// Latency samples per stage name (names are the detector's static stage strings).
class StageSamples {
 public:
  static constexpr size_t kMaxStages = 24;
  void reserve(size_t frames) {
    for (auto& v : samples_) v.reserve(frames);
  }
  // The stage's index (kMaxStages when there is no room for another name).
  size_t index(const char* name) {
    size_t i = 0;
    while (i < count_ && std::strcmp(names_[i], name) != 0) ++i;
    if (i == count_) {
      if (count_ == kMaxStages) return kMaxStages;
      names_[count_++] = name;
    }
    return i;
  }
  size_t add(const char* name, double ms) {
    const size_t i = index(name);
    if (i < kMaxStages && samples_[i].size() < samples_[i].capacity()) samples_[i].push_back(ms);
    return i;
  }
  size_t size() const { return count_; }
  const char* name(size_t i) const { return names_[i]; }
  std::vector<double>& samples(size_t i) { return samples_[i]; }

 private:
  const char* names_[kMaxStages] = {};
  std::vector<double> samples_[kMaxStages];
  size_t count_ = 0;
};

// One frame's figures, kept for --per-frame (fixed size: filled in the loop without allocation).
struct FrameRow {
  int64_t frame = -1;
  double total_ms = 0;
  double stage_ms[StageSamples::kMaxStages] = {};
  bool has_stage[StageSamples::kMaxStages] = {};
  uint32_t points = 0, voxels = 0, boxes = 0;
  std::array<uint32_t, 4> head_rows{};
  uint64_t rss_bytes = 0;  // after this frame
};

struct Summary {
  double median = 0, p95 = 0;
  size_t n = 0;
};

Summary summarise(std::vector<double> v) {
  Summary s;
  s.n = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  s.median = v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
  const size_t rank = static_cast<size_t>(std::ceil(0.95 * double(v.size())));  // nearest rank
  s.p95 = v[std::min(v.size(), std::max<size_t>(rank, 1)) - 1];
  return s;
}

// The reference's answers: latency_ms per stage over the answers (first left out, like ours).
struct ReferenceRun {
  std::vector<std::pair<std::string, Summary>> stages;
  size_t answers = 0;
  size_t last_boxes = 0;
  double wall_s = 0;
};

Expected<ReferenceRun> read_reference(const std::string& jsonl) {
  std::ifstream in(jsonl);
  if (!in) return Status::error(StatusCode::kIoError, "cannot read '%s'", jsonl.c_str());
  std::vector<std::pair<std::string, std::vector<double>>> samples;
  ReferenceRun r;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
    if (j.is_discarded() || !j.is_object()) return Status::error(StatusCode::kCorruptData, "'%s': a line is not JSON", jsonl.c_str());
    ++r.answers;
    if (auto b = j.find("boxes"); b != j.end() && b->is_array()) r.last_boxes = b->size();
    if (r.answers == 1) continue;
    auto lat = j.find("latency_ms");
    if (lat == j.end() || !lat->is_object()) continue;
    for (auto it = lat->begin(); it != lat->end(); ++it) {
      if (!it.value().is_number()) continue;
      auto s = std::find_if(samples.begin(), samples.end(), [&](const auto& p) { return p.first == it.key(); });
      if (s == samples.end()) samples.push_back({it.key(), {}}), s = samples.end() - 1;
      s->second.push_back(it.value().get<double>());
    }
  }
  for (auto& [name, v] : samples) r.stages.push_back({name, summarise(v)});
  return r;
}

// The source the reference reads: manifest: and frames: as they are, anything else written as a
// manifest of the same frames first.
Expected<std::string> reference_source(const BenchOptions& o, const drivers::SourceOptions& so, const std::string& dir) {
  if (o.source.rfind("manifest:", 0) == 0 || o.source.rfind("frames:", 0) == 0) return o.source;
  EP_ASSIGN_OR_RETURN(auto src, drivers::make_frame_source(o.source, so));
  EP_RETURN_IF_ERROR(src->open(drivers::FrameCapacities{1920, 1080, 1920, 1080, 200000}));
  EP_ASSIGN_OR_RETURN(drivers::Frame frame, drivers::Frame::allocate(src->info().capacities()));
  drivers::ManifestWriter w;
  EP_RETURN_IF_ERROR(w.open(dir, src->info().scene_name.empty() ? src->info().kind : src->info().scene_name));
  for (uint32_t i = 0; i < o.frames; ++i) {
    Status s = src->next(frame, std::chrono::milliseconds(5000));
    if (s.code() == StatusCode::kUnavailable) break;
    EP_RETURN_IF_ERROR(s.with_context("reading frame %u for the reference", i));
    EP_RETURN_IF_ERROR(w.add(frame));
  }
  EP_ASSIGN_OR_RETURN(std::string path, w.finish());
  return "manifest:" + path;
}

Status write_per_frame(const std::string& path, const std::vector<FrameRow>& rows, size_t count,
                       const std::vector<std::string>& names) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) return Status::error(StatusCode::kIoError, "cannot write '%s'", path.c_str());
  std::vector<char> buf(64 * 1024);
  for (size_t r = 0; r < count; ++r) {
    const FrameRow& row = rows[r];
    io::JsonWriter j(buf);
    j.begin_object();
    j.key("frame"), j.integer(row.frame);
    j.key("points"), j.unsigned_integer(row.points);
    j.key("voxels"), j.unsigned_integer(row.voxels);
    j.key("boxes"), j.unsigned_integer(row.boxes);
    j.key("rss_bytes"), j.unsigned_integer(row.rss_bytes);
    j.key("head_rows");
    j.begin_array();
    for (uint32_t n : row.head_rows) j.unsigned_integer(n);
    j.end_array();
    j.key("latency_ms");
    j.begin_object();
    for (size_t i = 0; i < names.size() && i < StageSamples::kMaxStages; ++i) {
      if (row.has_stage[i]) j.key(names[i]), j.number(row.stage_ms[i]);
    }
    j.key("total"), j.number(row.total_ms);
    j.end_object();
    j.end_object();
    j.append("\n");
    std::fwrite(buf.data(), 1, j.size(), f);
  }
  return std::fclose(f) == 0 ? Status::ok() : Status::error(StatusCode::kIoError, "writing '%s' failed", path.c_str());
}

// The official continuous mode recomputes everything after each frame: every image of frames
// 0..k-1 through the encoder and the whole network on all their points. Emulated with a
// multi-view answer over the first k frames: each view re-encoded (push), then one answer over
// all of their points (no scene sample cap) with the continuous pruning budget.
struct RecomputeRow {
  uint32_t frames = 0;
  double total_ms = 0;       // views + answer
  double views_ms = 0;       // the k pushes: image encoder, window store, depth points
  double answer_ms = 0;      // voxelize, backbone, fusion, head, NMS
  double ours_ms = 0;        // our continuous frame k (0 when not run)
  std::vector<std::pair<std::string, double>> answer_stages;
  uint32_t points = 0, voxels = 0;
  size_t boxes = 0;
};

Expected<std::vector<RecomputeRow>> emulate_recompute(const BenchOptions& o, const drivers::SourceOptions& base,
                                                      vk::Context& ctx, vk::KernelCache& kernels,
                                                      const model::ModelFile& model, perception::DetectorCapacities cap) {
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
    EP_ASSIGN_OR_RETURN(auto src, drivers::make_frame_source(o.source, so));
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

int fail(const char* what, const Status& s) { return cli::fail("bench", what, s); }

}  // namespace

int cmd_bench(int argc, char** argv) {
  BenchOptions o;
  bool help = false;
  if (Status s = parse(argc, argv, &o, &help); !s.is_ok()) {
    std::fprintf(stderr, "embodied bench: %s\n", s.message());
    usage();
    return 2;
  }
  if (help) {
    usage();
    return 0;
  }
  const auto t_begin = Clock::now();
  if (o.model.empty()) {
    if (Status s = ensure_default_model(cache_dir(o), &o.model, &o.checkpoint); !s.is_ok()) return fail("default model", s);
  }
  // The reference samples the official 10 000 points per view: another budget here would compare
  // answers on different inputs.
  if (o.reference && o.points && o.points != perception::DetectorCapacities{}.points_per_frame) {
    return fail("--reference", Status::error(StatusCode::kInvalidArgument,
                                             "the reference samples %u points per view; --points %u would compare "
                                             "different inputs",
                                             perception::DetectorCapacities{}.points_per_frame, o.points));
  }
  if (o.reference && o.checkpoint.empty()) o.checkpoint = fs::path(o.model).replace_extension(".pth").string();
  if (o.reference && !fs::exists(o.checkpoint)) {
    return fail("--reference", Status::error(StatusCode::kNotFound, "no checkpoint '%s' (give --checkpoint)", o.checkpoint.c_str()));
  }

  drivers::SourceOptions so;
  so.max_frames = o.frames;
  std::string ref_dir, ref_source;
  if (o.reference) {
    char tmpl[] = "/tmp/embodied-bench-XXXXXX";
    if (!::mkdtemp(tmpl)) return fail("--reference", Status(StatusCode::kIoError, "cannot create a temporary directory"));
    ref_dir = tmpl;
    auto rs = reference_source(o, so, ref_dir + "/input");
    if (!rs) return fail("writing the reference's input", rs.status());
    ref_source = *rs;
  }

  // --- start-up ------------------------------------------------------------------------------
  auto model = model::ModelFile::open(o.model);
  if (!model) return fail("model", model.status());
  auto source = drivers::make_frame_source(o.source, so);
  if (!source) return fail("source", source.status());
  if (Status s = (*source)->open(drivers::FrameCapacities{1920, 1080, 1920, 1080, 200000}); !s.is_ok()) {
    return fail("opening the source", s);
  }
  const drivers::SourceInfo& info = (*source)->info();
  auto ctx = vk::Context::create(vk::options_from_environment());
  if (!ctx) return fail("Vulkan", ctx.status());
  auto kernels = vk::KernelCache::create(**ctx);
  if (!kernels) return fail("Vulkan", kernels.status());
  const bool multiview = o.mode == "multiview";
  perception::DetectorCapacities cap;
  cap.window_views = multiview ? std::max(o.window, o.frames) : o.window;
  cap.image_width = std::max(info.colour_width, 1u);
  cap.image_height = std::max(info.colour_height, 1u);
  cap.depth_width = std::max(info.depth_width, 1u);
  cap.depth_height = std::max(info.depth_height, 1u);
  if (o.points) cap.points_per_frame = o.points;
  if (info.max_points) cap.points_per_frame = std::max(cap.points_per_frame, info.max_points);
  if (o.voxels) cap.voxels = o.voxels;
  else if (multiview) cap.voxels = cap.scene_points;
  perception::DetectorOptions dopt;
  dopt.explicit_points = info.max_points > 0;
  dopt.prune_budget = o.prune_budget;
  const auto t_create = Clock::now();
  auto det = perception::Detector::create(**ctx, **kernels, *model,
                                          multiview ? perception::DetectionMode::kMultiview : perception::DetectionMode::kContinuous,
                                          cap, dopt);
  if (!det) return fail("detector", det.status());
  const double create_ms = std::chrono::duration<double, std::milli>(Clock::now() - t_create).count();
  session::PoseStageOptions pso;
  pso.odometry = o.poses == "odometry";
  if (pso.odometry) pso.up = session::PoseStageOptions::Up::kAuto;
  auto pose_stage = session::PoseStage::create(**ctx, **kernels, pso, info);
  if (!pose_stage) return fail("--poses", pose_stage.status());
  auto queue = drivers::FrameQueue::create(4, info.capacities(), drivers::QueuePolicy::kWait);
  if (!queue) return fail("queue", queue.status());
  drivers::CaptureOptions copt;
  copt.max_frames = o.frames;
  auto poses = open_pose_source(o.poses, (*source)->info(), "bench");
  if (!poses) return fail("poses", poses.status());
  drivers::CaptureThread capture(**source, **queue, poses->get(), copt);

  StageSamples stages;
  stages.reserve(o.frames);
  std::vector<double> totals;
  totals.reserve(o.frames);
  std::vector<uint64_t> rss;
  rss.reserve(size_t(o.frames) + 1);
  std::vector<FrameRow> rows(o.per_frame.empty() ? 0 : o.frames);
  size_t row_count = 0;
  (*ctx)->seal();
  if (Status s = capture.start(); !s.is_ok()) return fail("capture", s);

  // --- the loop ------------------------------------------------------------------------------
  uint64_t frames = 0, refused = 0;
  double first_frame_ms = 0;
  alloc::Counts heap_before;
  vk::CreationCounts vk_before;
  Status loop_status;
  for (;;) {
    drivers::Frame* f = (*queue)->begin_read(std::chrono::milliseconds(200));
    if (!f) {
      if ((*queue)->closed()) break;
      continue;
    }
    if (frames == 0) {  // start-up ends here: everything exists, the capture thread runs
      heap_before = alloc::snapshot();
      vk_before = (*ctx)->creation_counts();
    }
    const auto t0 = Clock::now();
    Status s = (*pose_stage)->apply(*f);
    const double odometry_ms = (*pose_stage)->last_odometry_ms();
    if (s.is_ok()) s = (*det)->push_frame(session::to_frame_input(*f));
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    (*queue)->end_read();
    if (pso.odometry) {
      const size_t i = frames == 0 ? stages.index("odometry") : stages.add("odometry", odometry_ms);
      if (!multiview && row_count < rows.size() && i < StageSamples::kMaxStages)
        rows[row_count].stage_ms[i] = odometry_ms, rows[row_count].has_stage[i] = true;
    }
    if (!s.is_ok()) {
      if (s.code() == StatusCode::kInvalidArgument || s.code() == StatusCode::kCapacityExceeded) {
        ++refused;
        continue;
      }
      loop_status = s;
      break;
    }
    FrameRow* row = !multiview && row_count < rows.size() ? &rows[row_count++] : nullptr;
    if (row) {
      const perception::DetectionResult& a = (*det)->answer();
      row->frame = a.frame;
      row->total_ms = ms;
      row->points = a.points;
      row->voxels = a.voxels;
      row->boxes = static_cast<uint32_t>(a.boxes.size());
      row->head_rows = a.head_rows;
    }
    for (const perception::StageTime& t : (*det)->answer().latency) {
      if (multiview) break;
      // Pipelines compile at their first dispatch: the first frame stays out of the statistics.
      const size_t i = frames == 0 ? stages.index(t.name) : stages.add(t.name, t.ms);
      if (row && i < StageSamples::kMaxStages) row->stage_ms[i] = t.ms, row->has_stage[i] = true;
    }
    if (frames == 0) {
      first_frame_ms = ms;
    } else if (!multiview) {
      totals.push_back(ms);
    }
    ++frames;
    if (auto m = read_process_memory(); m && rss.size() < rss.capacity()) {
      rss.push_back(m->rss_bytes);
      if (row) row->rss_bytes = m->rss_bytes;
    }
  }
  if (loop_status.is_ok() && multiview && frames) {
    const auto t0 = Clock::now();
    loop_status = (*det)->finish();
    totals.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    if (loop_status.is_ok()) {
      for (const perception::StageTime& t : (*det)->answer().latency) stages.add(t.name, t.ms);
    }
  }
  const alloc::Counts heap = alloc::difference(alloc::snapshot(), heap_before);
  const vk::CreationCounts vk_after = (*ctx)->creation_counts();
  capture.request_stop();
  (*queue)->close();
  capture.join();
  (*ctx)->unseal_for_teardown();
  if (!loop_status.is_ok()) return fail("inference", loop_status);
  if (frames == 0) return fail("source", Status(StatusCode::kUnavailable, "the source delivered no frame"));
  const double loop_s = std::chrono::duration<double>(Clock::now() - t_begin).count();

  // --- our figures, taken before anything else runs --------------------------------------------
  ProcessMemory mem;
  if (auto m = read_process_memory()) mem = *m;
  const uint64_t steady = rss.empty() ? mem.rss_bytes : rss.back();
  const uint64_t after_first = rss.empty() ? mem.rss_bytes : rss.front();
  const auto exe = file_bytes("/proc/self/exe");
  const uint64_t binary = exe ? *exe : 0;
  const vk::Footprint fp = (*det)->device_footprint();
  const uint64_t host_arena = (*det)->host_bytes();
  const size_t last_boxes = (*det)->answer().boxes.size();
  const uint32_t last_voxels = (*det)->answer().voxels;
  const uint64_t voxel_overflow = (*det)->counters().voxel_overflow;
  const uint64_t vk_created = (vk_after.objects - vk_before.objects) + (vk_after.allocations - vk_before.allocations) +
                              (vk_after.refused - vk_before.refused);
  const double driver_per_frame = double(heap.driver + heap.codec) / double(frames);
  std::vector<std::string> stage_names;  // the detector's names: copied, the detector goes first
  for (size_t i = 0; i < stages.size(); ++i) stage_names.push_back(stages.name(i));
  std::vector<std::pair<std::string, Summary>> lat;
  for (size_t i = 0; i < stages.size(); ++i) lat.push_back({stage_names[i], summarise(stages.samples(i))});
  lat.push_back({"total", summarise(totals)});
  if (!o.per_frame.empty()) {
    if (Status s = write_per_frame(o.per_frame, rows, row_count, stage_names); !s.is_ok()) return fail("--per-frame", s);
  }
  det->reset();

  // --- the official recompute-everything continuous mode, emulated -----------------------------
  std::vector<RecomputeRow> recompute;
  if (!o.recompute_at.empty()) {
    auto r = emulate_recompute(o, so, **ctx, **kernels, *model, cap);
    if (!r) return fail("--recompute-at", r.status());
    recompute = std::move(r).value();
    for (RecomputeRow& rr : recompute) {
      if (rr.frames <= row_count) rr.ours_ms = rows[rr.frames - 1].total_ms;
    }
  }

  // --- the reference -------------------------------------------------------------------------
  ReferenceRun ref;
  if (o.reference) {
    const std::string out = ref_dir + "/reference.jsonl";
    const uint32_t threads = o.reference_threads ? o.reference_threads : std::max(1u, std::thread::hardware_concurrency());
    const auto t0 = Clock::now();
    Status s = run_checked({"/usr/bin/python3", source_dir() + "/tools/reference/detect.py", "--checkpoint", o.checkpoint,
                            "--source", ref_source, "--mode", o.mode, "--max-frames", std::to_string(o.frames), "--out", out,
                            "--threads", std::to_string(threads), "--window", std::to_string(o.window)},
                           "tools/reference/detect.py");
    if (!s.is_ok()) return fail("reference", s);
    auto r = read_reference(out);
    if (!r) return fail("reference", r.status());
    ref = std::move(r).value();
    ref.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
    std::error_code ec;
    fs::remove_all(ref_dir, ec);
  }

  // --- report --------------------------------------------------------------------------------
  const char* cats[] = {"weights", "activations", "state", "staging"};

  if (o.json) {
    std::vector<char> buf(1 << 20);
    io::JsonWriter j(buf);
    j.begin_object();
    j.key("source"), j.string(o.source);
    j.key("model"), j.string(o.model);
    j.key("mode"), j.string(o.mode);
    j.key("device"), j.string((*ctx)->device_name());
    j.key("frames"), j.unsigned_integer(frames);
    j.key("refused_frames"), j.unsigned_integer(refused);
    j.key("startup_ms"), j.number(create_ms);
    j.key("first_frame_ms"), j.number(first_frame_ms);
    j.key("latency_ms");
    j.begin_object();
    for (const auto& [name, s] : lat) {
      j.key(name);
      j.begin_object();
      j.key("median"), j.number(s.median);
      j.key("p95"), j.number(s.p95);
      j.key("samples"), j.unsigned_integer(s.n);
      j.end_object();
    }
    j.end_object();
    j.key("host_rss_bytes");
    j.begin_object();
    j.key("peak"), j.unsigned_integer(mem.peak_rss_bytes);
    j.key("steady"), j.unsigned_integer(steady);
    j.key("after_first_frame"), j.unsigned_integer(after_first);
    j.end_object();
    j.key("host_arena_bytes"), j.unsigned_integer(host_arena);
    j.key("device_bytes");
    j.begin_object();
    for (int c = 0; c < vk::kCategoryCount; ++c) j.key(cats[c]), j.unsigned_integer(fp.bytes[c]);
    j.key("total"), j.unsigned_integer(fp.total());
    j.end_object();
    j.key("binary_bytes"), j.unsigned_integer(binary);
    j.key("allocations_after_startup");
    j.begin_object();
    j.key("heap"), j.unsigned_integer(heap.project());
    j.key("vulkan"), j.unsigned_integer(vk_created);
    j.key("heap_hooks_installed"), j.raw(alloc::hooks_installed() ? "true" : "false");
    j.end_object();
    j.key("driver_allocations_per_frame"), j.number(driver_per_frame);
    j.key("boxes_last_answer"), j.unsigned_integer(last_boxes);
    j.key("voxels"), j.unsigned_integer(last_voxels);
    j.key("voxel_overflow"), j.unsigned_integer(voxel_overflow);
    j.key("wall_s"), j.number(loop_s);
    if (!recompute.empty()) {
      j.key("recompute_everything");
      j.begin_array();
      for (const RecomputeRow& r : recompute) {
        j.begin_object();
        j.key("frames"), j.unsigned_integer(r.frames);
        j.key("total_ms"), j.number(r.total_ms);
        j.key("views_ms"), j.number(r.views_ms);
        j.key("answer_ms"), j.number(r.answer_ms);
        j.key("ours_ms"), j.number(r.ours_ms);
        j.key("ratio"), j.number(r.total_ms > 0 ? r.ours_ms / r.total_ms : 0.0);
        j.key("points"), j.unsigned_integer(r.points);
        j.key("voxels"), j.unsigned_integer(r.voxels);
        j.key("boxes"), j.unsigned_integer(r.boxes);
        j.key("answer_stages_ms");
        j.begin_object();
        for (const auto& [n, ms] : r.answer_stages) j.key(n), j.number(ms);
        j.end_object();
        j.end_object();
      }
      j.end_array();
    }
    if (o.reference) {
      j.key("reference");
      j.begin_object();
      j.key("answers"), j.unsigned_integer(ref.answers);
      j.key("boxes_last_answer"), j.unsigned_integer(ref.last_boxes);
      j.key("wall_s"), j.number(ref.wall_s);
      j.key("latency_ms");
      j.begin_object();
      for (const auto& [name, s] : ref.stages) {
        j.key(name);
        j.begin_object();
        j.key("median"), j.number(s.median);
        j.key("p95"), j.number(s.p95);
        j.end_object();
      }
      j.end_object();
      j.end_object();
    }
    j.end_object();
    j.append("\n");
    if (j.overflowed()) return fail("report", Status(StatusCode::kInternal, "the JSON report overflowed its buffer"));
    std::fwrite(buf.data(), 1, j.size(), stdout);
    return 0;
  }

  std::printf("embodied bench: %s, %s mode, %" PRIu64 " frames (%" PRIu64 " refused) on %s\n", o.source.c_str(), o.mode.c_str(),
              frames, refused, (*ctx)->device_name().c_str());
  std::printf("model %s; start-up %.0f ms, first frame %.0f ms (pipelines compile at first use)\n", o.model.c_str(), create_ms,
              first_frame_ms);
  std::printf("\nlatency per frame (ms, frames after the first)%s\n", o.reference ? ", beside the PyTorch reference" : "");
  std::printf("  %-12s %10s %10s", "stage", "median", "p95");
  if (o.reference) std::printf("   %10s %10s", "ref median", "ref p95");
  std::printf("\n");
  auto ref_stage = [&](const std::string& name) -> const Summary* {
    const std::string want = name == "host_nms" ? "nms" : name;
    for (const auto& [n, s] : ref.stages)
      if (n == want) return &s;
    return nullptr;
  };
  for (const auto& [name, s] : lat) {
    std::printf("  %-12s %10.2f %10.2f", name.c_str(), s.median, s.p95);
    if (o.reference) {
      if (const Summary* r = ref_stage(name)) std::printf("   %10.2f %10.2f", r->median, r->p95);
    }
    std::printf("\n");
  }
  if (o.reference) {
    for (const auto& [n, s] : ref.stages) {
      bool shown = n == "nms";
      for (const auto& [m, unused] : lat) shown = shown || m == n;
      if (!shown) std::printf("  %-12s %10s %10s   %10.2f %10.2f\n", n.c_str(), "", "", s.median, s.p95);
    }
    std::printf("  reference: %zu answers in %.1f s (it recomputes every view per answer); boxes in the last answer: %zu "
                "(ours %zu)\n",
                ref.answers, ref.wall_s, ref.last_boxes, last_boxes);
  }
  if (!recompute.empty()) {
    std::printf("\nrecompute-everything emulation (every view re-encoded, the network on all points) vs ours:\n");
    std::printf("  %6s %12s %12s %12s %12s %8s\n", "frame", "ours ms", "recompute", "views ms", "answer ms", "ratio");
    for (const RecomputeRow& r : recompute) {
      std::printf("  %6u %12.1f %12.1f %12.1f %12.1f %8.3f\n", r.frames, r.ours_ms, r.total_ms, r.views_ms, r.answer_ms,
                  r.total_ms > 0 ? r.ours_ms / r.total_ms : 0.0);
    }
  }
  std::printf("\nhost RSS: peak %.1f MiB, steady %.1f MiB (after the first frame %.1f MiB); host arena %.1f MiB\n",
              mem.peak_rss_bytes / 1048576.0, steady / 1048576.0, after_first / 1048576.0, host_arena / 1048576.0);
  std::printf("device bytes:");
  for (int c = 0; c < vk::kCategoryCount; ++c) std::printf(" %s %.1f MiB%s", cats[c], fp.bytes[c] / 1048576.0, c + 1 < vk::kCategoryCount ? "," : "");
  std::printf(" (total %.1f MiB)\n", fp.total() / 1048576.0);
  std::printf("binary: %.1f MiB\n", binary / 1048576.0);
  std::printf("allocations after start-up: heap %" PRIu64 "%s, Vulkan %" PRIu64 "; driver allocations per frame %.1f\n",
              heap.project(), alloc::hooks_installed() ? "" : " (hooks not linked)", vk_created, driver_per_frame);
  return 0;
}

}  // namespace ep::cli
