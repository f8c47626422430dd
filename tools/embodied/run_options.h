// Options of `embodied run`, by concern (command_line.h says how options are added). The
// session's options (source, poses, alignment, mode, capacities) are shared with `embodied
// bench` (session_options.h); the rest are run's own.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "embodied/core/status.h"
#include "tools/embodied/command_line.h"
#include "tools/embodied/session_options.h"

namespace ep::cli {

// How many frames the loop takes.
struct LoopArgs {
  int64_t max_frames = -1;  // -1: the whole source
  uint32_t every = 1;       // every K-th frame of the source
};
void add_options(CommandLine& cl, LoopArgs& a);

// What runs on the frames, with each task's own settings.
struct TaskArgs {
  std::string task = "detect";      // detect | ground | occupancy
  bool fp16_weights = false;        // weights stored as halves (occupancy: 3D neck and head; ground: text path)
  // --task detect
  bool keep_pitch_roll = false;
  uint32_t max_boxes = 100000;      // boxes written per answer (the best; the rest are counted)
  bool max_boxes_given = false;     // --max-boxes was given (refused for the other tasks)
  // --task ground
  std::vector<std::string> prompts;  // --prompt, repeatable
  uint32_t top_k = 10;               // boxes per prompt: the answer and the next top_k - 1
  bool top_k_given = false;          // --top-k was given (refused for the other tasks)
  // --task occupancy
  bool recompute_volume = false;    // rebuild the image volume from every window view each frame
  bool plan = false;                // print the memory plan and exit, allocating nothing
};
void add_options(CommandLine& cl, TaskArgs& a);

// Where answers, dumps and pictures go.
struct OutputArgs {
  std::string out = "-";  // JSON lines ('-' = stdout, '' = none)
  std::string dump;       // directory for intermediate tensors
  std::string overlay;    // directory for overlay PNGs (boxes projected into the image)
  std::string top_down;   // directory for top-down PNGs of the map (detect: voxel points, box footprints)
  std::string ply;        // directory for PLY files (detect: voxel points and box wireframes;
                          // occupancy: occupied cells)
  std::string png;        // directory for a top-down PNG per answer (occupancy)
  bool quiet = false;     // no start, status and summary lines
};
void add_options(CommandLine& cl, OutputArgs& a);

struct RunOptions {
  std::string model;
  SourceArgs source;
  PipelineArgs pipeline;
  LoopArgs loop;
  TaskArgs task;
  OutputArgs output;
  TrajectoryArgs trajectory;
};
// Every option of `embodied run`, with the help's sections and footer.
void add_options(CommandLine& cl, RunOptions& o);
// The combinations the options refuse (a task's options given to another task, ...).
Status check_run_options(const RunOptions& o);

}  // namespace ep::cli
