// Options of the session that `embodied run` and `embodied bench` both open (session.h), by
// concern: where frames and poses come from and how the scene is aligned (SourceArgs), the
// pipeline's mode and capacities (PipelineArgs), and the poses the frames used (TrajectoryArgs). An option both commands take goes here; one
// command's own options live in its options header (run_options.h, bench/bench_options.h).
#pragma once

#include <cstdint>
#include <string>

#include "tools/embodied/command_line.h"

namespace ep::cli {

struct SourceArgs {
  std::string uri = "synthetic:";  // --source
  std::string poses;               // a pose source URI (tum:FILE, tum:-, matrices:FILE, fixed:...) or odometry
  std::string axis_align;          // source | identity | FILE | 16 numbers
  std::string up;                  // auto | +z | -y | x,y,z (builds an axis alignment from an up vector)
};
void add_options(CommandLine& cl, SourceArgs& a);
// The SOURCE schemes, for the commands' help footers.
std::string sources_help();

struct PipelineArgs {
  std::string mode = "continuous";  // continuous | multiview
  uint32_t window = 50;
  uint32_t voxels = 0;              // 0 = the mode's default
  bool window_given = false;        // --window was given (tasks differ in the default)
  float map_radius = 0.f;           // continuous: the rolling map's radius in metres (0 = the model's default)
  bool full_recompute = false;      // continuous: every row recomputed each frame (the exactness reference)
  bool multiview() const { return mode == "multiview"; }
};
void add_options(CommandLine& cl, PipelineArgs& a);
// The combinations the pipeline options refuse (the rolling map is continuous only).
Status check_pipeline_args(const PipelineArgs& a);

// The pose stage's record of the poses the frames used (session/pose_stage.h).
struct TrajectoryArgs {
  std::string trajectory_out;  // TUM lines, camera to the answers' world ('-' = stdout, '' = none)
};
void add_options(CommandLine& cl, TrajectoryArgs& a);

}  // namespace ep::cli
