#include "tools/embodied/bench/bench_options.h"

#include "embodied/perception/detector.h"
#include "tools/embodied/bench/process.h"

namespace ep::cli {
namespace {

// --recompute-at K1,K2,...: frame counts of 1 .. 100 000.
const CLI::Validator& frame_list_check() {
  static const CLI::Validator v(
      [](std::string& s) -> std::string {
        bool digits = !s.empty() && s.size() <= 6;
        for (char c : s) digits = digits && c >= '0' && c <= '9';
        const unsigned long k = digits ? std::stoul(s) : 0;
        if (k == 0 || k > 100000) return "'" + s + "' is not a frame count (1 .. 100000)";
        return {};
      },
      "", "FRAMES");
  return v;
}

}  // namespace

void add_options(CommandLine& cl, BenchOptions& o) {
  CLI::App& app = cl.app();
  const std::vector<std::string> tasks = {"detect", "occupancy", "ground"};
  app.add_option("--task", o.task,
                 "what is measured: detection per frame, occupancy per answer, grounding per prompt after the "
                 "scene state")
      ->check(choice_check(tasks))
      ->type_name(choices_text(tasks))
      ->group("Pipeline");
  app.add_option("--prompt", o.prompts, "ground: a prompt, answered on every scene state (repeat for more)")
      ->allow_extra_args(false)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll)
      ->default_str("")
      ->type_name("TEXT")
      ->group("Ground");
  app.add_option("--vocab", o.vocab,
                 "ground: the RoBERTa tokenizer folder (vocab.json, merges.txt) for the generated model and the "
                 "reference (default: ../shared/data/roberta-base beside the source tree)")
      ->type_name("DIR")
      ->group("Ground");
  app.add_option("--model", o.model,
                 "the model file (default: a seeded random tiny model of the task generated into the cache directory)")
      ->type_name("FILE")
      ->group("Input");
  app.add_flag("--fp16-weights,--fp16", o.fp16_weights,
               "weights stored as halves, as embodied run's flag (occupancy: the 3D neck and head; ground: the text "
               "path); the reference keeps its fp32 weights")
      ->group("Input");
  app.add_flag("--full-width", o.full_width,
               "generate (once, into the cache directory) a seeded random model of the official width instead of "
               "the tiny one: gigabytes, minutes per frame on a CPU")
      ->group("Input");
  add_options(cl, o.source);
  app.add_option("--frames", o.frames, "frames through the loop")->check(positive_count_check())->type_name("N")->group("Input");
  add_options(cl, o.pipeline);
  app.add_option("--points", o.points, "the per-view point budget (default: the detector's)")
      ->check(positive_count_check())
      ->type_name("N")
      ->default_str("")
      ->group("Pipeline");
  app.add_option("--prune-budget", o.prune_budget, "the head's pruning budget instead of the model's (soak runs at tiny widths)")
      ->check(positive_count_check())
      ->type_name("N")
      ->default_str("")
      ->group("Pipeline");
  app.add_option("--cache-dir", o.cache_dir,
                 "where the default model is generated (else $EP_CACHE_DIR, $XDG_CACHE_HOME/embodied-perceptron, "
                 "~/.cache/embodied-perceptron)")
      ->type_name("DIR")
      ->group("Input");
  app.add_flag("--reference", o.reference,
               "also run the task's PyTorch reference (tools/reference/detect.py, occupancy.py, ground.py) on the same "
               "frames with the same threads and print both side by side")
      ->group("Reference");
  app.add_option("--checkpoint", o.checkpoint, "the reference's checkpoint (default: FILE.pth beside --model FILE)")
      ->type_name("X.pth")
      ->group("Reference");
  app.add_option("--reference-threads", o.reference_threads, "the reference's threads (default: one per core)")
      ->check(positive_count_check())
      ->type_name("N")
      ->default_str("")
      ->group("Reference");
  app.add_option("--recompute-at", o.recompute_at,
                 "after the loop, emulate the official recompute-everything continuous mode at these frame counts "
                 "(a multi-view answer over frames 0..k-1: every image re-encoded, all points, the continuous "
                 "pruning budget) and report its cost beside ours at frame k")
      ->delimiter(',')
      ->allow_extra_args(false)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll)
      ->check(frame_list_check())
      ->default_str("")
      ->type_name("K1,K2,...")
      ->group("Report");
  app.add_option("--per-frame", o.per_frame, "one JSON line per frame (latency by stage, points, voxels)")
      ->type_name("FILE.jsonl")
      ->group("Report");
  app.add_flag("--against-full-recompute", o.against_full_recompute,
               "continuous: a second detector recomputing every row runs on the same frames, each frame pushed to "
               "both in turn: both latencies, their ratio, and whether the answers agree")
      ->group("Pipeline");
  add_options(cl, o.trajectory);
  app.add_flag("--json", o.json, "one JSON object on stdout")->group("Report");
  app.footer(sources_help() +
             "\nRuns the loop without output writers: latency per stage (median, p95), host RSS (peak, steady),\n"
      "device bytes per category, binary size, allocations after start-up, driver allocations per frame.");
}

const char* model_kind(const BenchOptions& o) {
  if (o.task == "occupancy") return "occupancy";
  if (o.task == "ground") return "grounding";
  return "detection";
}

std::string vocab_dir(const BenchOptions& o) {
  return o.vocab.empty() ? source_dir() + "/../shared/data/roberta-base" : o.vocab;
}

Status check_bench_options(const BenchOptions& o) {
  if (o.task == "ground" && o.prompts.empty()) return Status(StatusCode::kInvalidArgument, "--task ground needs --prompt TEXT");
  if (o.task != "ground" && !o.prompts.empty()) return Status(StatusCode::kInvalidArgument, "--prompt is for --task ground");
  if (o.task != "ground" && !o.vocab.empty()) return Status(StatusCode::kInvalidArgument, "--vocab is for --task ground");
  if (o.task == "detect" && o.fp16_weights) {
    return Status(StatusCode::kInvalidArgument, "--fp16-weights is for --task occupancy and --task ground");
  }
  if (o.full_width && !o.model.empty()) return Status(StatusCode::kInvalidArgument, "--full-width generates the model: give it or --model");
  if (o.task != "detect") {
    // The detector's own measurements.
    const char* detect_only = !o.recompute_at.empty()       ? "--recompute-at"
                              : o.against_full_recompute   ? "--against-full-recompute"
                              : !o.per_frame.empty()       ? "--per-frame"
                              : o.prune_budget             ? "--prune-budget"
                                                           : nullptr;
    if (detect_only) return Status::error(StatusCode::kInvalidArgument, "%s is for --task detect", detect_only);
  }
  if (o.task == "occupancy" && o.pipeline.map_radius > 0.f) {  // as run: read, then ignored otherwise
    return Status(StatusCode::kInvalidArgument,
                  "--map-radius is for --task detect and --task ground (the occupancy grid is fixed in the aligned world)");
  }
  // The reference samples the official 10 000 points per view: another budget here would compare
  // answers on different inputs.
  const uint32_t official = perception::DetectorCapacities{}.points_per_frame;
  if (o.reference && o.points && o.points != official) {
    return Status::error(StatusCode::kInvalidArgument,
                         "--reference: the reference samples %u points per view; --points %u would compare different inputs",
                         official, o.points);
  }
  EP_RETURN_IF_ERROR(check_pipeline_args(o.pipeline));
  if (o.against_full_recompute && o.pipeline.full_recompute) {
    return Status(StatusCode::kInvalidArgument, "--full-recompute and --against-full-recompute: give one");
  }
  if (o.against_full_recompute && o.pipeline.multiview()) {
    return Status(StatusCode::kInvalidArgument, "--against-full-recompute is for --mode continuous");
  }
  if (o.reference && !o.source.poses.empty()) {
    return Status(StatusCode::kInvalidArgument, "--reference reads the source's own poses: --poses would compare different inputs");
  }
  // The emulated recompute reads the source's poses and alignment; the pose stage would have
  // given the loop others.
  if (!o.recompute_at.empty() && o.source.poses == "odometry") {
    return Status(StatusCode::kInvalidArgument,
                  "--recompute-at reads the source's own poses: --poses odometry would compare different inputs");
  }
  if ((o.reference || !o.recompute_at.empty()) && o.source.up == "auto") {
    return Status(StatusCode::kInvalidArgument,
                  "--reference and --recompute-at read the source's own alignment: --up auto would compare different "
                  "inputs");
  }
  if (o.json && o.trajectory.trajectory_out == "-") {
    return Status(StatusCode::kInvalidArgument, "--json writes stdout: give --trajectory-out a file");
  }
  return Status::ok();
}

}  // namespace ep::cli
