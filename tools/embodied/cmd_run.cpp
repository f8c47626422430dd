// embodied run: the on-robot perception loop. A capture thread reads the source into a
// bounded queue (live cameras drop the oldest frame when inference is slower, recordings and
// synthetic sources wait); the inference thread runs the detector and writes one JSON line per
// answer. SIGINT / SIGTERM stop it cleanly with every output flushed.
#include <chrono>
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "capture/capture_thread.h"
#include "capture/frame_queue.h"
#include "capture/shutdown.h"
#include "core/alloc_stats.h"
#include "model/model_file.h"
#include "perception/detection_json.h"
#include "perception/detector.h"
#include "source_factory.h"
#include "tools/embodied/command.h"
#include "tools/embodied/run_common.h"
#include "tools/embodied/run_options.h"
#include "vk/context.h"
#include "vk/kernel_cache.h"

namespace ep::cli {
namespace {

using drivers::Frame;

class AnswerWriter {
 public:
  Status open(const std::string& path, const perception::Detector& det) {
    if (path.empty()) return Status::ok();
    file_ = path == "-" ? stdout : std::fopen(path.c_str(), "w");
    if (!file_) return Status::error(StatusCode::kIoError, "cannot write '%s'", path.c_str());
    own_ = path != "-";
    for (const std::string& n : det.class_names()) names_.push_back(n);
    size_t longest = 8;
    for (const std::string& n : det.class_names()) longest = std::max(longest, n.size());
    buffer_.resize(64 * 1024 + perception::detection_json_bytes_per_box(longest) * 20000);
    boxes_.reserve(20000 * 9);
    labels_.reserve(20000);
    scores_.reserve(20000);
    return Status::ok();
  }
  Status write(const perception::Detector& det, uint64_t dropped_frames) {
    if (!file_) return Status::ok();
    const perception::DetectionResult& a = det.answer();
    boxes_.clear();
    labels_.clear();
    scores_.clear();
    for (const perception::DetectionBox& b : a.boxes) {
      boxes_.insert(boxes_.end(), b.box.begin(), b.box.end());
      labels_.push_back(b.label);
      scores_.push_back(b.score);
    }
    perception::StageLatency lat[16];
    size_t nl = 0;
    for (const perception::StageTime& t : a.latency) {
      if (nl < 16) lat[nl++] = {t.name, t.ms};
    }
    const perception::DetectorCounters& c = det.counters();
    const perception::NamedCounter extra[] = {{"frames_without_depth", c.frames_without_depth},
                                              {"points", a.points},
                                              {"voxels", a.voxels}};
    perception::DetectionAnswer j;
    j.frame = a.frame;
    if (a.has_timestamp) j.timestamp = a.timestamp;
    j.boxes = boxes_;
    j.labels = labels_;
    j.scores = scores_;
    j.class_names = names_;
    j.latency_ms = std::span<const perception::StageLatency>(lat, nl);
    j.host_bytes = det.host_bytes();
    j.device_bytes = det.device_footprint().total();
    j.dropped_frames = dropped_frames;
    j.refused_frames = c.refused_frames;
    j.voxel_overflow = c.voxel_overflow;
    j.dropped_boxes = a.dropped_boxes;
    j.extra_counters = extra;
    EP_ASSIGN_OR_RETURN(size_t n, perception::write_detection_json_line(j, buffer_));
    if (std::fwrite(buffer_.data(), 1, n, file_) != n || std::fflush(file_) != 0) {
      return Status(StatusCode::kIoError, "writing the answer failed");
    }
    return Status::ok();
  }
  ~AnswerWriter() {
    if (own_ && file_) std::fclose(file_);
  }

 private:
  std::FILE* file_ = nullptr;
  bool own_ = false;
  std::vector<std::string_view> names_;
  std::vector<char> buffer_;
  std::vector<float> boxes_, scores_;
  std::vector<uint32_t> labels_;
};

int fail(const char* what, const Status& s) {
  std::fprintf(stderr, "embodied run: %s: %s\n", what, s.message());
  return 1;
}

}  // namespace

int cmd_run(int argc, char** argv) {
  RunOptions o;
  bool help = false;
  if (Status s = parse_run_options(argc, argv, &o, &help); !s.is_ok()) {
    std::fprintf(stderr, "embodied run: %s\n", s.message());
    print_run_usage("run");
    return 2;
  }
  if (help) {
    print_run_usage("run");
    return 0;
  }
  if (o.task == "occupancy") return run_occupancy(o);
  auto model = model::ModelFile::open(o.model);
  if (!model) return fail("model", model.status());

  drivers::SourceOptions so;
  if (!o.axis_align.empty()) {
    auto a = drivers::parse_axis_align_option(o.axis_align);
    if (!a) return fail("--axis-align", a.status());
    so.axis_align = *a;
  } else if (!o.up.empty()) {
    auto a = drivers::parse_up_option(o.up);
    if (!a) return fail("--up", a.status());
    so.axis_align = *a;
  }
  auto source = drivers::make_frame_source(o.source, so);
  if (!source) return fail("source", source.status());
  if (Status s = (*source)->open(drivers::FrameCapacities{1920, 1080, 1920, 1080, 200000}); !s.is_ok()) {
    return fail("opening the source", s);
  }
  const drivers::SourceInfo& info = (*source)->info();
  std::unique_ptr<drivers::PoseSource> poses;
  if (!o.poses.empty()) {
    auto p = drivers::make_pose_source(o.poses);
    if (!p) return fail("--poses", p.status());
    if (Status s = (*p)->open(); !s.is_ok()) return fail("opening the pose source", s);
    poses = std::move(p).value();
  }

  auto ctx = vk::Context::create(vk::options_from_environment());
  if (!ctx) return fail("Vulkan", ctx.status());
  auto kernels = vk::KernelCache::create(**ctx);
  if (!kernels) return fail("Vulkan", kernels.status());
  const bool multiview = o.mode == "multiview";
  perception::DetectorCapacities cap;
  cap.window_views = o.window;
  cap.image_width = std::max(info.colour_width, 1u);
  cap.image_height = std::max(info.colour_height, 1u);
  cap.depth_width = std::max(info.depth_width, 1u);
  cap.depth_height = std::max(info.depth_height, 1u);
  if (info.max_points) cap.points_per_frame = std::max(cap.points_per_frame, info.max_points);
  if (o.voxels) cap.voxels = o.voxels;
  else if (multiview) cap.voxels = cap.scene_points;
  perception::DetectorOptions dopt;
  dopt.explicit_points = info.max_points > 0;
  dopt.keep_pitch_roll = o.keep_pitch_roll;
  dopt.max_output_boxes = o.max_boxes;
  dopt.dump = !o.dump.empty();
  auto det = perception::Detector::create(**ctx, **kernels, *model, multiview ? perception::DetectionMode::kMultiview
                                                                              : perception::DetectionMode::kContinuous,
                                          cap, dopt);
  if (!det) return fail("detector", det.status());
  AnswerWriter writer;
  if (Status s = writer.open(o.out, **det); !s.is_ok()) return fail("output", s);

  auto queue = drivers::FrameQueue::create(4, info.capacities(),
                                           info.live ? drivers::QueuePolicy::kDropOldest : drivers::QueuePolicy::kWait);
  if (!queue) return fail("queue", queue.status());
  drivers::CaptureOptions copt;
  copt.max_frames = o.max_frames;
  copt.every = o.every;
  drivers::CaptureThread capture(**source, **queue, poses.get(), copt);
  drivers::install_shutdown_handlers();
  if (Status s = capture.start(); !s.is_ok()) return fail("capture", s);
  if (!o.quiet) {
    std::fprintf(stderr, "embodied run: %s on %s, %s mode, device %s\n", o.source.c_str(), info.kind.c_str(),
                 o.mode.c_str(), (*ctx)->device_name().c_str());
  }

  int exit_code = 0;
  uint64_t answers = 0, frames = 0;
  const auto t_start = std::chrono::steady_clock::now();
  for (;;) {
    if (drivers::shutdown_requested()) break;
    Frame* f = (*queue)->begin_read(std::chrono::milliseconds(200));
    if (!f) {
      if ((*queue)->closed()) break;
      continue;
    }
    ++frames;
    Status s = (*det)->push_frame(to_input(*f));
    const int64_t index = static_cast<int64_t>(f->index);
    (*queue)->end_read();
    if (!s.is_ok()) {
      if (s.code() == StatusCode::kInvalidArgument || s.code() == StatusCode::kCapacityExceeded) {
        std::fprintf(stderr, "embodied run: %s\n", s.message());  // refused, counted; the loop goes on
        continue;
      }
      exit_code = fail("inference", s);
      break;
    }
    if (!multiview) {
      if (Status w = writer.write(**det, (*queue)->stats().dropped); !w.is_ok()) {
        exit_code = fail("output", w);
        break;
      }
      ++answers;
      if (!o.dump.empty()) {
        if (Status d = (*det)->write_dump(frame_dir(o.dump, index)); !d.is_ok()) {
          exit_code = fail("dump", d);
          break;
        }
      }
      if (!o.quiet) {
        std::fprintf(stderr, "frame %lld: %zu boxes, %u voxels, %.0f ms\n", static_cast<long long>(index),
                     (*det)->answer().boxes.size(), (*det)->answer().voxels,
                     (*det)->answer().latency.size() > 1 ? (*det)->answer().latency[1].ms : 0.0);
      }
    }
  }
  capture.request_stop();
  (*queue)->close();
  capture.join();
  if (exit_code == 0 && multiview && !drivers::shutdown_requested()) {
    if (Status s = (*det)->finish(); !s.is_ok()) {
      exit_code = fail("multi-view answer", s);
    } else if (Status w = writer.write(**det, (*queue)->stats().dropped); !w.is_ok()) {
      exit_code = fail("output", w);
    } else {
      ++answers;
      if (!o.dump.empty()) {
        if (Status d = (*det)->write_dump(o.dump); !d.is_ok()) exit_code = fail("dump", d);
      }
    }
  }
  if (exit_code == 0 && capture.end_status().code() != StatusCode::kOk &&
      capture.end_status().code() != StatusCode::kUnavailable) {
    exit_code = fail("source", capture.end_status());
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  if (!o.quiet) {
    const perception::DetectorCounters& c = (*det)->counters();
    std::fprintf(stderr,
                 "embodied run: %" PRIu64 " frames, %" PRIu64 " answers, %" PRIu64 " refused, %" PRIu64
                 " dropped, %.1f s; device memory %.1f MiB, host arena %.1f MiB\n",
                 frames, answers, c.refused_frames, (*queue)->stats().dropped, secs,
                 double((*det)->device_footprint().total()) / (1 << 20), double((*det)->host_bytes()) / (1 << 20));
  }
  return exit_code;
}

}  // namespace ep::cli
