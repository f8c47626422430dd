// `embodied bench --reference`: a PyTorch reference of the task (tools/reference/detect.py,
// occupancy.py, ground.py) on the same frames, its latency and its last answer read from its
// JSON lines for the side-by-side report.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "embodied/core/status.h"
#include "embodied/drivers/source_factory.h"
#include "tools/embodied/bench/bench_options.h"
#include "tools/embodied/bench/stage_samples.h"

namespace ep::cli {

// What the reference reads: manifest: and frames: sources as they are, anything else written as
// a manifest of the same frames into a temporary directory (removed by run_reference).
struct ReferenceInput {
  std::string dir;     // the temporary directory
  std::string source;  // the reference's --source
};
Expected<ReferenceInput> prepare_reference_input(const BenchOptions& o, const drivers::SourceOptions& so);

// One prompt's answer (ours or the reference's): the ids and the best box.
struct PromptAnswer {
  std::string prompt;
  std::vector<int32_t> tokens;
  bool found = false;
  std::array<float, 9> box{};  // centre, size, ZXY Euler
  float score = 0;
  std::string error;           // the prompt was refused (invalid UTF-8)
};

// The reference's answers: latency_ms per stage over the answers (the first left out, like ours).
struct ReferenceRun {
  std::vector<std::pair<std::string, Summary>> stages;
  size_t answers = 0;
  size_t last_boxes = 0;
  double wall_s = 0;
  std::vector<uint8_t> last_labels;  // occupancy: the last answer's grid
  uint32_t last_occupied = 0;
  std::vector<PromptAnswer> prompts;  // ground: the last answer's prompts
};

// Latency samples by name, filled line by line.
using ReferenceSamples = std::vector<std::pair<std::string, std::vector<double>>>;
void add_sample(ReferenceSamples& s, const std::string& name, double ms);

// Reads one JSON line of the reference into `r`; `measured` is false for the first answer,
// whose latency is left out.
using ReferenceLineReader = Status (*)(const nlohmann::json& line, bool measured, ReferenceSamples& s, ReferenceRun& r);

// The reference `script` (under tools/reference) with the arguments of the task; --checkpoint,
// --source, --max-frames, --threads and --out are added here.
struct ReferenceCommand {
  std::string script;
  std::vector<std::string> args;
  ReferenceLineReader read = nullptr;
};
Expected<ReferenceRun> run_reference(const BenchOptions& o, const ReferenceInput& input, const ReferenceCommand& command);

// The detector's reference (tools/reference/detect.py) and its reader.
ReferenceCommand detect_reference(const BenchOptions& o);

}  // namespace ep::cli
