// Pieces `embodied run` shares between its tasks (detect, ground, occupancy): the task
// interface the capture loop drives, and where continuous dumps go.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "embodied/core/status.h"
#include "embodied/model/model_file.h"
#include "embodied/perception/answer_json.h"
#include "embodied/perception/frame_input.h"
#include "embodied/session/pose_stage.h"
#include "embodied/drivers/frame_source.h"
#include "tools/embodied/run_options.h"
#include "embodied/vk/context.h"
#include "embodied/vk/kernel_cache.h"

namespace ep::cli {

// What the loop adds to every answer line besides the pipeline's own: the pose stage's
// latency, counters and members (session/pose_stage.h).
struct AnswerExtras {
  std::span<const perception::StageLatency> latency;
  std::span<const perception::NamedCounter> counters;
  std::span<const perception::JsonMember> members;
};

// What the loop runs: one pipeline with its answer writer.
class Task {
 public:
  virtual ~Task() = default;
  virtual Status push(const perception::FrameInput& f) = 0;
  virtual Status finish() = 0;
  // Multi-view: the scene's given points for the answer finish() makes (the pipeline's
  // set_scene_points()).
  virtual Status set_scene_points(std::span<const float> xyz) = 0;
  virtual Status write(uint64_t dropped_frames, const AnswerExtras& extras) = 0;  // the current answer as one line
  virtual Status dump(const std::string& dir) = 0;
  // Optional pictures of the answer (overlay PNG, PLY); `colour` is the answer's frame, if any.
  virtual Status write_outputs(const perception::FrameInput* colour) {
    (void)colour;
    return Status::ok();
  }
  // The answer in a few words for the status line (e.g. "12 boxes, 9000 voxels").
  virtual void describe_answer(std::span<char> out) const = 0;
  virtual uint64_t refused_frames() const = 0;
  virtual uint64_t device_bytes() const = 0;
  virtual vk::ProfileReport profile_report() const = 0;  // empty unless EP_PROFILE_DISPATCHES
  virtual uint64_t host_bytes() const = 0;
};

// The status line after each frame: frame, the answer (multiview: "view taken", the answer
// comes at the end), the loop's latency for the frame, frames / drops / refusals so far, and
// memory.
struct StatusLine {
  int64_t frame = 0;
  bool view_only = false;
  double latency_ms = 0;
  uint64_t frames = 0, dropped = 0, refused = 0;
  uint64_t device_bytes = 0, rss_bytes = 0;
};
void print_status_line(const Task& task, const StatusLine& line);

// The pose stage's share of an answer line: the "odometry" latency, its counters and the
// "world" member, in storage owned by this object.
class PoseStageExtras {
 public:
  const AnswerExtras& make(const session::PoseStage& stage);

 private:
  perception::StageLatency latency_[1];
  perception::NamedCounter counters_[3];
  perception::JsonMember members_[1];
  AnswerExtras extras_;
};

// One line on stderr the first time the run's world is fixed (the up direction it rests on).
void print_world_fix(const session::PoseStage& stage, const char* command);

// DUMP/frame_XXXXXX: where a continuous answer's dump goes.
std::string frame_dir(const std::string& dump, int64_t frame);

// --task occupancy (cmd_run_occupancy.cpp): the predictor for the source, with its JSON, PNG
// and PLY writers; and --plan, the memory plan without allocating (no source is opened).
Expected<std::unique_ptr<Task>> make_occupancy_task(const RunOptions& o, vk::Context& ctx, vk::KernelCache& kernels,
                                                    const model::ModelFile& model, const drivers::SourceInfo& info,
                                                    bool given_points);
int print_occupancy_plan(const RunOptions& o);

}  // namespace ep::cli
