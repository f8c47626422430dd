// Options of `embodied bench` (command_line.h says how options are added). The session's
// options (source, poses, alignment, mode, capacities) are shared with `embodied run`.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "embodied/core/status.h"
#include "tools/embodied/command_line.h"
#include "tools/embodied/session_options.h"

namespace ep::cli {

struct BenchOptions {
  std::string task = "detect";  // detect | occupancy | ground
  std::vector<std::string> prompts;  // ground: answered on every scene state
  std::string vocab;       // ground: the RoBERTa tokenizer folder; "" = ../shared/data/roberta-base beside the tree
  bool full_width = false;  // the generated model at the official width instead of the tiny one
  bool fp16_weights = false;  // occupancy: the 3D neck and head weights as halves; ground: the text path's
  std::string model;       // "" = the generated tiny model of the task
  std::string checkpoint;  // the reference's checkpoint; "" = the model's .pth sibling
  std::string cache_dir;   // where the generated model goes; "" = the environment's cache (default_model.h)
  SourceArgs source;
  PipelineArgs pipeline;
  TrajectoryArgs trajectory;
  uint32_t frames = 20;
  uint32_t points = 0;             // 0 = the detector's default budget
  uint32_t prune_budget = 0;       // 0 = the model's budget for the mode
  uint32_t reference_threads = 0;  // 0 = one per core
  std::string per_frame;           // JSON lines, one per frame: latency by stage, points, voxels
  std::vector<uint32_t> recompute_at;  // frame counts at which to emulate recompute-everything
  bool json = false;
  bool reference = false;
  bool against_full_recompute = false;  // continuous: a second detector with --full-recompute on the same frames
};
void add_options(CommandLine& cl, BenchOptions& o);
// The model kind of tools/make_random_checkpoint.py for the task.
const char* model_kind(const BenchOptions& o);
// The tokenizer folder (--vocab, else the data folder's RoBERTa files).
std::string vocab_dir(const BenchOptions& o);
// The combinations the options refuse.
Status check_bench_options(const BenchOptions& o);

}  // namespace ep::cli
