#include "tools/embodied/session_options.h"

#include <cmath>

#include "embodied/drivers/source_registry.h"

namespace ep::cli {

void add_options(CommandLine& cl, SourceArgs& a) {
  CLI::App& app = cl.app();
  app.add_option("--source", a.uri, "where frames come from (SOURCE below)")->type_name("SOURCE")->group("Input");
  app.add_option("--poses", a.poses,
                 "a separate pose source: tum:FILE, tum:- (stdin), matrices:FILE, fixed:[16 or 7 numbers], or "
                 "odometry (from the depth frames alone, on the device; the source's own poses are ignored) "
                 "(default: the source's own poses; a camera without them is fixed at the origin)")
      ->type_name("POSES")
      ->group("Input");
  CLI::Option* align = app.add_option("--axis-align", a.axis_align,
                                      "the scene's axis alignment: source (the recording's), identity, a 4x4 text "
                                      "FILE or 16 numbers (default: source)")
                           ->type_name("ALIGN")
                           ->group("Input");
  CLI::Option* up = app.add_option("--up", a.up,
                                   "build the axis alignment from the world's up vector: auto (from the first "
                                   "frame's floor and other horizontal planes; the default with --poses odometry), "
                                   "+z, -y, x,y,z (with odometry: in the first camera's axes)")
                        ->type_name("UP")
                        ->group("Input");
  cl.exclusive(align, up, "both say how the scene is aligned: give one");
}

std::string sources_help() {
  using drivers::SourceKind;
  return "SOURCE: " + drivers::source_usages(SourceKind::kRecording) + ",\n        " +
         drivers::source_usages(SourceKind::kCamera) + ", " + drivers::source_usages(SourceKind::kGenerated);
}

void add_options(CommandLine& cl, PipelineArgs& a) {
  CLI::App& app = cl.app();
  const std::vector<std::string> modes = {"continuous", "multiview"};
  app.add_option("--mode", a.mode, "continuous: an answer per frame; multiview: one answer for the source's views")
      ->check(choice_check(modes))
      ->type_name(choices_text(modes))
      ->group("Pipeline");
  app.add_option("--window", a.window,
                 "views kept for fusion (continuous) or per answer (multiview); --task occupancy: 20 unless given")
      ->check(positive_count_check())
      ->type_name("N")
      ->each([&a](const std::string&) { a.window_given = true; })
      ->group("Pipeline");
  app.add_option("--voxels", a.voxels, "rows of the voxel set (default: the mode's)")
      ->check(positive_count_check())
      ->type_name("N")
      ->default_str("")
      ->group("Pipeline");
  app.add_option("--map-radius", a.map_radius,
                 "continuous: the rolling map keeps the voxels within R metres of the camera "
                 "(default 0: no distance rule, the oldest voxels go when the set could not take another frame)")
      ->check(CLI::NonNegativeNumber)
      ->type_name("R")
      ->default_str("")
      ->group("Pipeline");
  app.add_flag("--full-recompute", a.full_recompute,
               "continuous: recompute every row each frame (the incremental path's exactness reference)")
      ->group("Pipeline");
}

Status check_pipeline_args(const PipelineArgs& a) {
  if (a.multiview() && (a.map_radius > 0.f || a.full_recompute)) {
    return Status(StatusCode::kInvalidArgument, "--map-radius and --full-recompute are for --mode continuous");
  }
  if (!std::isfinite(a.map_radius)) {
    return Status(StatusCode::kInvalidArgument, "--map-radius: not a distance in metres");
  }
  return Status::ok();
}

void add_options(CommandLine& cl, TrajectoryArgs& a) {
  cl.app()
      .add_option("--trajectory-out", a.trajectory_out,
                  "the pose every frame used, camera to the answers' world, one TUM line per frame (timestamp tx ty "
                  "tz qx qy qz qw; '-': stdout); a frame without one is a comment saying why")
      ->type_name("FILE")
      ->group("Output");
}

}  // namespace ep::cli
