// The measured runs of `embodied bench --task occupancy|ground`, each in its own file
// (occupancy_loop.cpp, grounding_loop.cpp): the task created on the session, the frames fed
// through it (frame_feed.h), its figures written into the report; and the task's PyTorch
// reference with the reader of its answers.
#pragma once

#include "embodied/core/status.h"
#include "embodied/model/model_file.h"
#include "tools/embodied/bench/bench_options.h"
#include "tools/embodied/bench/bench_report.h"
#include "tools/embodied/bench/reference_run.h"
#include "tools/embodied/session.h"

namespace ep::cli {

// Occupancy: one answer per frame in continuous mode (the image volume over the last --window
// views, 20 by default as in embodied run), one for the views in multi-view mode; latency per
// stage and the total per answer, after the first.
Status bench_occupancy(const BenchOptions& o, Session& session, const model::ModelFile& model, BenchReport& report);
ReferenceCommand occupancy_reference(const BenchOptions& o);

// Grounding: every --prompt on each scene state; the scene state's time (latency_ms.scene_state)
// apart from each prompt's answer (text encoder, decoder, post-processing: latency_ms.total).
Status bench_grounding(const BenchOptions& o, Session& session, const model::ModelFile& model, BenchReport& report);
ReferenceCommand grounding_reference(const BenchOptions& o);

// The occupancy window both sides use.
uint32_t occupancy_window(const BenchOptions& o);

}  // namespace ep::cli
