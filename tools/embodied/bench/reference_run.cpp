#include "tools/embodied/bench/reference_run.h"

#include <stdlib.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "embodied/drivers/frame.h"
#include "embodied/drivers/recorded/manifest_writer.h"
#include "tools/embodied/bench/process.h"

namespace ep::cli {
namespace {

Expected<ReferenceRun> read_reference(const std::string& jsonl, ReferenceLineReader read) {
  std::ifstream in(jsonl);
  if (!in) return Status::error(StatusCode::kIoError, "cannot read '%s'", jsonl.c_str());
  ReferenceSamples samples;
  ReferenceRun r;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
    if (j.is_discarded() || !j.is_object()) return Status::error(StatusCode::kCorruptData, "'%s': a line is not JSON", jsonl.c_str());
    ++r.answers;
    EP_RETURN_IF_ERROR(read(j, r.answers > 1, samples, r).with_context("'%s', answer %zu", jsonl.c_str(), r.answers));
  }
  for (auto& [name, v] : samples) r.stages.push_back({name, summarise(v)});
  return r;
}

// detect.py: its stages as they are, the boxes of the last answer.
Status read_detection_line(const nlohmann::json& j, bool measured, ReferenceSamples& samples, ReferenceRun& r) {
  if (auto b = j.find("boxes"); b != j.end() && b->is_array()) r.last_boxes = b->size();
  if (!measured) return Status::ok();
  auto lat = j.find("latency_ms");
  if (lat == j.end() || !lat->is_object()) return Status::ok();
  for (auto it = lat->begin(); it != lat->end(); ++it) {
    if (it.value().is_number()) add_sample(samples, it.key(), it.value().get<double>());
  }
  return Status::ok();
}

// The frames of the source written as a manifest into `dir`.
Expected<std::string> write_manifest(const BenchOptions& o, const drivers::SourceOptions& so, const std::string& dir) {
  EP_ASSIGN_OR_RETURN(auto src, drivers::make_frame_source(o.source.uri, so));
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

}  // namespace

Expected<ReferenceInput> prepare_reference_input(const BenchOptions& o, const drivers::SourceOptions& so) {
  char tmpl[] = "/tmp/embodied-bench-XXXXXX";
  if (!::mkdtemp(tmpl)) return Status(StatusCode::kIoError, "cannot create a temporary directory");
  ReferenceInput in;
  in.dir = tmpl;
  const std::string& uri = o.source.uri;
  if (uri.rfind("manifest:", 0) == 0 || uri.rfind("frames:", 0) == 0) {
    in.source = uri;
    return in;
  }
  auto written = write_manifest(o, so, in.dir + "/input");
  if (!written) return written.status().with_context("writing the reference's input");
  in.source = *written;
  return in;
}

void add_sample(ReferenceSamples& samples, const std::string& name, double ms) {
  auto s = std::find_if(samples.begin(), samples.end(), [&](const auto& p) { return p.first == name; });
  if (s == samples.end()) samples.push_back({name, {}}), s = samples.end() - 1;
  s->second.push_back(ms);
}

ReferenceCommand detect_reference(const BenchOptions& o) {
  return {"detect.py", {"--mode", o.pipeline.mode, "--window", std::to_string(o.pipeline.window)}, read_detection_line};
}

Expected<ReferenceRun> run_reference(const BenchOptions& o, const ReferenceInput& input, const ReferenceCommand& command) {
  const std::string out = input.dir + "/reference.jsonl";
  const uint32_t threads = o.reference_threads ? o.reference_threads : std::max(1u, std::thread::hardware_concurrency());
  const std::string what = "tools/reference/" + command.script;
  std::vector<std::string> args = {"/usr/bin/python3", source_dir() + "/" + what, "--checkpoint", o.checkpoint,
                                   "--source", input.source};
  args.insert(args.end(), command.args.begin(), command.args.end());
  args.insert(args.end(), {"--max-frames", std::to_string(o.frames), "--out", out, "--threads", std::to_string(threads)});
  const auto t0 = std::chrono::steady_clock::now();
  EP_RETURN_IF_ERROR(run_checked(args, what.c_str()));
  EP_ASSIGN_OR_RETURN(ReferenceRun r, read_reference(out, command.read));
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::error_code ec;
  std::filesystem::remove_all(input.dir, ec);
  return r;
}

}  // namespace ep::cli
