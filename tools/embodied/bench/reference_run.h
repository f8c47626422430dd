// `embodied bench --reference`: the PyTorch reference (tools/reference/detect.py) on the same
// frames, its per-stage latency read from its answers for the side-by-side report.
#pragma once

#include <string>
#include <utility>
#include <vector>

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

// The reference's answers: latency_ms per stage over the answers (the first left out, like ours).
struct ReferenceRun {
  std::vector<std::pair<std::string, Summary>> stages;
  size_t answers = 0;
  size_t last_boxes = 0;
  double wall_s = 0;
};
Expected<ReferenceRun> run_reference(const BenchOptions& o, const ReferenceInput& input);

}  // namespace ep::cli
