// Pieces `embodied run` shares between its tasks (detect, ground, occupancy): the task
// interface the capture loop drives, and where continuous dumps go.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "core/status.h"
#include "model/model_file.h"
#include "perception/detector.h"
#include "frame_source.h"
#include "tools/embodied/run_options.h"
#include "vk/context.h"
#include "vk/kernel_cache.h"

namespace ep::cli {

// What the loop runs: one pipeline with its answer writer.
class Task {
 public:
  virtual ~Task() = default;
  virtual Status push(const perception::FrameInput& f) = 0;
  virtual Status finish() = 0;
  virtual Status write(uint64_t dropped_frames) = 0;  // the current answer as one line
  virtual Status dump(const std::string& dir) = 0;
  // Optional pictures of the answer (overlay PNG, PLY); `colour` is the answer's frame, if any.
  virtual Status write_outputs(const perception::FrameInput* colour) {
    (void)colour;
    return Status::ok();
  }
  virtual void report_frame(int64_t index) const = 0;
  virtual uint64_t refused_frames() const = 0;
  virtual uint64_t device_bytes() const = 0;
  virtual uint64_t host_bytes() const = 0;
};

// DUMP/frame_XXXXXX: where a continuous answer's dump goes.
std::string frame_dir(const std::string& dump, int64_t frame);

// --task occupancy (cmd_run_occupancy.cpp): the predictor for the source, with its JSON, PNG
// and PLY writers; and --plan, the memory plan without allocating (no source is opened).
Expected<std::unique_ptr<Task>> make_occupancy_task(const RunOptions& o, vk::Context& ctx, vk::KernelCache& kernels,
                                                    const model::ModelFile& model, const drivers::SourceInfo& info);
int print_occupancy_plan(const RunOptions& o);

}  // namespace ep::cli
