#include "tools/embodied/run_options.h"

#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace ep::cli {
namespace {

bool parse_u32(const char* s, uint32_t* out) {
  char* end = nullptr;
  const unsigned long long v = std::strtoull(s, &end, 10);
  if (!*s || *end || v > 0xFFFFFFFFull) return false;
  *out = static_cast<uint32_t>(v);
  return true;
}

}  // namespace

void print_run_usage(const char* command) {
  std::fprintf(stderr,
               "usage: embodied %s --model FILE [--source SOURCE] [--task detect|ground|occupancy] [--mode continuous|multiview]\n"
               "                    [--out FILE.jsonl|-] [--dump DIR] [--max-frames N] [--every K]\n"
               "                    [--poses POSES|odometry] [--axis-align source|identity|FILE|16 numbers]\n"
               "                    [--up auto|+z|-y|x,y,z] [--trajectory-out FILE]\n"
               "                    [--window N] [--voxels N] [--max-boxes N] [--keep-pitch-roll] [--quiet]\n"
               "                    [--overlay DIR] [--ply DIR] (detect: boxes over the image, voxel points and boxes)\n"
               "  SOURCE: manifest:PATH, frames:DIR, scannet:DIR, tum:DIR, demo:DIR, v4l2:/dev/videoN[?depth=...],\n"
               "          openni2:[URI], libcamera:ID, synthetic:[?frames=N] (default synthetic:)\n"
               "  ground: --prompt TEXT [--prompt TEXT ...] [--top-k K] [--fp16-weights]\n"
               "  occupancy: [--fp16-weights] [--png DIR] [--ply DIR] [--recompute-volume] [--plan]\n"
               "             (--plan prints the memory plan without allocating; --model may then be\n"
               "              definition:models/occupancy.json[:variant], default variant official)\n"
               "  --poses odometry: poses from the depth frames alone (on the device), the source's own ignored;\n"
               "  --up auto: the up direction from the first frame's floor and other horizontal planes (the\n"
               "  default with odometry); --trajectory-out: the pose of every answer, camera to the answers'\n"
               "  world, one TUM line per frame (timestamp tx ty tz qx qy qz qw).\n"
               "  Writes one JSON object per answer (continuous: per frame; multiview: one for the source).\n",
               command);
}

Status parse_run_options(int argc, char** argv, RunOptions* o, bool* help) {
  *help = false;
  for (int i = 1; i < argc; ++i) {
    const char* a = argv[i];
    auto value = [&](const char* name) -> const char* {
      if (i + 1 >= argc) return nullptr;
      (void)name;
      return argv[++i];
    };
    auto need = [&](const char* v, const char* name) -> Status {
      return v ? Status::ok() : Status::error(StatusCode::kInvalidArgument, "%s needs a value", name);
    };
    if (!std::strcmp(a, "--help") || !std::strcmp(a, "-h")) {
      *help = true;
      return Status::ok();
    } else if (!std::strcmp(a, "--keep-pitch-roll")) {
      o->keep_pitch_roll = true;
    } else if (!std::strcmp(a, "--quiet")) {
      o->quiet = true;
    } else if (!std::strcmp(a, "--fp16-weights") || !std::strcmp(a, "--fp16")) {
      o->fp16_weights = true;
    } else if (!std::strcmp(a, "--recompute-volume")) {
      o->recompute_volume = true;
    } else if (!std::strcmp(a, "--plan")) {
      o->plan = true;
    } else {
      const char* v = value(a);
      EP_RETURN_IF_ERROR(need(v, a));
      if (!std::strcmp(a, "--model")) o->model = v;
      else if (!std::strcmp(a, "--source")) o->source = v;
      else if (!std::strcmp(a, "--task")) o->task = v;
      else if (!std::strcmp(a, "--mode")) o->mode = v;
      else if (!std::strcmp(a, "--out")) o->out = v;
      else if (!std::strcmp(a, "--dump")) o->dump = v;
      else if (!std::strcmp(a, "--overlay")) o->overlay = v;
      else if (!std::strcmp(a, "--ply")) o->ply = v;
      else if (!std::strcmp(a, "--poses")) o->poses = v;
      else if (!std::strcmp(a, "--axis-align")) o->axis_align = v;
      else if (!std::strcmp(a, "--up")) o->up = v;
      else if (!std::strcmp(a, "--trajectory-out")) o->trajectory_out = v;
      else if (!std::strcmp(a, "--prompt")) o->prompts.push_back(v);
      else if (!std::strcmp(a, "--png")) o->png = v;
      else if (!std::strcmp(a, "--max-frames")) {
        uint32_t n;
        if (!parse_u32(v, &n)) return Status::error(StatusCode::kInvalidArgument, "--max-frames: '%s' is not a count", v);
        o->max_frames = n;
      } else if (!std::strcmp(a, "--every") || !std::strcmp(a, "--window") || !std::strcmp(a, "--voxels") ||
                 !std::strcmp(a, "--max-boxes") || !std::strcmp(a, "--top-k")) {
        uint32_t n;
        if (!parse_u32(v, &n) || n == 0) return Status::error(StatusCode::kInvalidArgument, "%s: '%s' is not a positive count", a, v);
        if (!std::strcmp(a, "--every")) o->every = n;
        else if (!std::strcmp(a, "--window")) o->window = n, o->window_given = true;
        else if (!std::strcmp(a, "--voxels")) o->voxels = n;
        else if (!std::strcmp(a, "--top-k")) o->top_k = n;
        else o->max_boxes = n;
      } else {
        return Status::error(StatusCode::kInvalidArgument, "unknown option '%s'", a);
      }
    }
  }
  if (o->model.empty()) return Status(StatusCode::kInvalidArgument, "--model FILE is required");
  if (o->task != "detect" && o->task != "ground" && o->task != "occupancy") {
    return Status::error(StatusCode::kUnsupported, "--task %s is not available (detect, ground and occupancy are)",
                         o->task.c_str());
  }
  if (o->task != "occupancy" && (o->recompute_volume || o->plan || !o->png.empty())) {
    return Status(StatusCode::kInvalidArgument, "--recompute-volume, --plan and --png are for --task occupancy");
  }
  if (o->task == "detect" && o->fp16_weights) {
    return Status(StatusCode::kInvalidArgument, "--fp16-weights is for --task occupancy and --task ground");
  }
  if (o->task != "detect" && !o->overlay.empty()) {
    return Status(StatusCode::kInvalidArgument, "--overlay is for --task detect (occupancy: --png)");
  }
  if (o->task == "ground" && o->prompts.empty()) return Status(StatusCode::kInvalidArgument, "--task ground needs --prompt TEXT");
  if (o->task != "ground" && !o->prompts.empty()) return Status(StatusCode::kInvalidArgument, "--prompt is for --task ground");
  if (!o->axis_align.empty() && !o->up.empty()) {
    return Status(StatusCode::kInvalidArgument, "--axis-align and --up both say how the scene is aligned: give one");
  }
  if (o->mode != "continuous" && o->mode != "multiview") {
    return Status::error(StatusCode::kInvalidArgument, "--mode must be continuous or multiview, not '%s'", o->mode.c_str());
  }
  return Status::ok();
}

}  // namespace ep::cli
