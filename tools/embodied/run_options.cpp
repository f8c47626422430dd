#include "tools/embodied/run_options.h"

namespace ep::cli {

void add_options(CommandLine& cl, LoopArgs& a) {
  CLI::App& app = cl.app();
  app.add_option("--max-frames", a.max_frames, "take at most N frames (after --every)")
      ->check(count_check())
      ->type_name("N")
      ->default_str("all")
      ->group("Input");
  app.add_option("--every", a.every, "take every K-th frame of the source")
      ->check(positive_count_check())
      ->type_name("K")
      ->group("Input");
}

void add_options(CommandLine& cl, TaskArgs& a) {
  CLI::App& app = cl.app();
  const std::vector<std::string> tasks = {"detect", "ground", "occupancy"};
  app.add_option("--task", a.task, "3D boxes, language-grounded boxes, or a semantic occupancy grid")
      ->check(choice_check(tasks))
      ->type_name(choices_text(tasks))
      ->group("Pipeline");
  app.add_flag("--fp16-weights,--fp16", a.fp16_weights,
               "weights stored as halves (ground: the text path; occupancy: the 3D neck and head)")
      ->group("Pipeline");
  app.add_flag("--keep-pitch-roll", a.keep_pitch_roll, "detect: output the decoded pitch and roll, not the official zeros")
      ->group("Detect");
  app.add_option("--max-boxes", a.max_boxes, "detect: boxes written per answer (the best; the rest are counted)")
      ->check(positive_count_check())
      ->each([&a](const std::string&) { a.max_boxes_given = true; })
      ->type_name("N")
      ->group("Detect");
  app.add_option("--prompt", a.prompts, "ground: a prompt, grounded on every scene state (repeat for more)")
      ->allow_extra_args(false)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll)
      ->default_str("")
      ->type_name("TEXT")
      ->group("Ground");
  app.add_option("--top-k", a.top_k, "ground: boxes per prompt (the answer and the next K - 1)")
      ->check(positive_count_check())
      ->each([&a](const std::string&) { a.top_k_given = true; })
      ->type_name("K")
      ->group("Ground");
  app.add_flag("--recompute-volume", a.recompute_volume,
               "occupancy: rebuild the image volume from every window view each frame")
      ->group("Occupancy");
  app.add_flag("--plan", a.plan,
               "occupancy: print the memory plan and exit, allocating nothing (--model may then be "
               "definition:models/occupancy.json[:variant], default variant official)")
      ->group("Occupancy");
}

void add_options(CommandLine& cl, OutputArgs& a) {
  CLI::App& app = cl.app();
  app.add_option("--out", a.out,
                 "JSON lines, one per answer: FILE, '-' (stdout), '' (none), or a stream to any number of clients, "
                 "unix:PATH or tcp:HOST:PORT [?ring=BYTES&clients=N&max_dropped=N&sndbuf=BYTES] (docs/streaming.md)")
      ->type_name("FILE|STREAM")
      ->group("Output");
  app.add_option("--dump", a.dump, "the intermediate tensors (docs/dump-names.md)")->type_name("DIR")->group("Output");
  app.add_option("--overlay", a.overlay, "detect: a PNG per answer with the boxes over the image")
      ->type_name("DIR")
      ->group("Output");
  app.add_option("--top-down", a.top_down,
                 "detect: a PNG per answer of the map seen from above: the voxel points and the boxes' footprints")
      ->type_name("DIR")
      ->group("Output");
  app.add_option("--ply", a.ply, "PLY files (detect: voxel points and box wireframes; occupancy: occupied cells)")
      ->type_name("DIR")
      ->group("Output");
  app.add_option("--png", a.png, "occupancy: a top-down PNG per answer")->type_name("DIR")->group("Output");
  app.add_flag("--quiet", a.quiet, "no start, status and summary lines on stderr")->group("Output");
}

void add_options(CommandLine& cl, RunOptions& o) {
  CLI::App& app = cl.app();
  app.add_option("--model", o.model,
                 "the model file (tools/convert_checkpoint.py); detect: the installed demo model when not given "
                 "(share/embodied-perceptron/models/demo-detection.epm, a random tiny network to try the loop)")
      ->type_name("FILE")
      ->group("Input");
  add_options(cl, o.source);
  add_options(cl, o.loop);
  add_options(cl, o.pipeline);
  add_options(cl, o.task);
  add_options(cl, o.output);
  add_options(cl, o.trajectory);
  cl.allow_config_file();
  app.footer(sources_help() + "\nWrites one JSON object per answer (continuous: per frame; multiview: one for the source).");
}

Status check_run_options(const RunOptions& o) {
  const TaskArgs& t = o.task;
  if (t.task != "occupancy" && (t.recompute_volume || t.plan || !o.output.png.empty())) {
    return Status(StatusCode::kInvalidArgument, "--recompute-volume, --plan and --png are for --task occupancy");
  }
  if (t.task == "detect" && t.fp16_weights) {
    return Status(StatusCode::kInvalidArgument, "--fp16-weights is for --task occupancy and --task ground");
  }
  if (t.task != "detect" && !o.output.overlay.empty()) {
    return Status(StatusCode::kInvalidArgument, "--overlay is for --task detect (occupancy: --png)");
  }
  if (t.task != "detect" && !o.output.top_down.empty()) {
    return Status(StatusCode::kInvalidArgument, "--top-down is for --task detect (occupancy: --png)");
  }
  // A task's options given to another task would be read and then ignored: refused instead.
  if (t.task == "ground" && !o.output.ply.empty()) {
    return Status(StatusCode::kInvalidArgument, "--ply is for --task detect and --task occupancy");
  }
  if (t.task != "detect" && (t.keep_pitch_roll || t.max_boxes_given)) {
    return Status(StatusCode::kInvalidArgument, "--keep-pitch-roll and --max-boxes are for --task detect");
  }
  if (t.task != "ground" && t.top_k_given) return Status(StatusCode::kInvalidArgument, "--top-k is for --task ground");
  if (o.trajectory.trajectory_out == "-" && o.output.out == "-") {
    return Status(StatusCode::kInvalidArgument, "--trajectory-out - and the answers would both go to stdout: give --out FILE");
  }
  if (t.task == "ground" && t.prompts.empty()) return Status(StatusCode::kInvalidArgument, "--task ground needs --prompt TEXT");
  if (t.task != "ground" && !t.prompts.empty()) return Status(StatusCode::kInvalidArgument, "--prompt is for --task ground");
  if (t.task == "occupancy" && o.pipeline.map_radius > 0.f) {
    return Status(StatusCode::kInvalidArgument,
                  "--map-radius is for --task detect and --task ground (the occupancy grid is fixed in the aligned world)");
  }
  return check_pipeline_args(o.pipeline);
}

}  // namespace ep::cli
