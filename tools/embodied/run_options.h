// Options of `embodied run` and `embodied bench`, parsed from the command line.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "embodied/core/status.h"

namespace ep::cli {

struct RunOptions {
  std::string model;
  std::string source = "synthetic:";
  std::string task = "detect";
  std::string mode = "continuous";  // continuous | multiview
  std::string out = "-";            // JSON lines ('-' = stdout, '' = none)
  std::string dump;                 // directory for intermediate tensors
  std::string overlay;              // directory for overlay PNGs (boxes projected into the image)
  std::string ply;                  // directory for PLY files (detect: voxel points and box wireframes;
                                    // occupancy: occupied cells)
  std::string poses;                // a pose source URI (tum:FILE, tum:-, matrices:FILE, fixed:...) or odometry
  std::string axis_align;           // source | identity | FILE | 16 numbers
  std::string up;                   // auto | +z | -y | x,y,z (builds an axis alignment from an up vector)
  std::string trajectory_out;       // the poses used, TUM lines ('-' = stdout)
  int64_t max_frames = -1;
  uint32_t every = 1;
  uint32_t window = 50;
  uint32_t voxels = 0;              // 0 = the mode's default
  uint32_t max_boxes = 100000;      // boxes written per answer (the best; the rest are counted)
  bool window_given = false;        // --window was on the command line (tasks differ in the default)
  bool keep_pitch_roll = false;
  bool quiet = false;
  bool fp16_weights = false;        // weights stored as halves (occupancy: 3D neck and head; ground: text path)
  // --task ground
  std::vector<std::string> prompts;  // --prompt, repeatable
  uint32_t top_k = 10;               // boxes per prompt: the answer and the next top_k - 1
  // --task occupancy
  bool recompute_volume = false;    // rebuild the image volume from every window view each frame
  bool plan = false;                // print the memory plan and exit, allocating nothing
  std::string png;                  // directory for a top-down PNG per answer
};

// argv[0] is the subcommand's name. kInvalidArgument with a message on a bad option; `help` set
// when --help was given.
Status parse_run_options(int argc, char** argv, RunOptions* out, bool* help);
void print_run_usage(const char* command);

}  // namespace ep::cli
