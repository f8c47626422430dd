// embodied run --task occupancy: the task the capture loop (cmd_run.cpp) drives around
// perception::OccupancyPredictor, one JSON line per answer (perception/occupancy_json.h),
// optional top-down PNGs and PLYs of the occupied cells, dumps; and --plan, the memory plan of a
// model without allocating it.
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "embodied/io/image_codec.h"
#include "embodied/model/model_definition.h"
#include "embodied/model/model_file.h"
#include "embodied/perception/occupancy.h"
#include "embodied/perception/occupancy_json.h"
#include "tools/embodied/answer_sink.h"
#include "tools/embodied/command.h"
#include "tools/embodied/run_common.h"
#include "tools/embodied/session.h"
#include "embodied/vk/context.h"
#include "embodied/vk/kernel_cache.h"

namespace ep::cli {
namespace {

int fail(const char* what, const Status& s) { return cli::fail("run", what, s); }

// A class colour (BGR): 0 (empty) black, the others spread over the hue circle.
cv::Vec3b class_colour(uint32_t label) {
  if (label == 0) return {0, 0, 0};
  const double h = std::fmod(label * 0.618033988749895, 1.0) * 179.0;
  const uint8_t s = label % 2 ? 200 : 255, v = label % 3 ? 255 : 190;
  cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(h, s, v)), bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  return bgr.at<cv::Vec3b>(0, 0);
}

std::string answer_file(const std::string& dir, int64_t frame, const char* ext) {
  char buf[48];
  std::snprintf(buf, sizeof(buf), "/occupancy_%06lld.%s", static_cast<long long>(frame), ext);
  return dir + buf;
}

// Top-down: per (x, y) column the label of the highest occupied cell, 8 x 8 pixels per cell,
// +x to the right and +y up (the image's first row is the largest y).
Status write_png(const std::string& path, const perception::OccupancyGrid& g, std::span<const uint8_t> labels) {
  const int s = 8, X = int(g.shape[0]), Y = int(g.shape[1]), Z = int(g.shape[2]);
  try {
    cv::Mat img(Y * s, X * s, CV_8UC3, cv::Scalar(0, 0, 0));
    for (int x = 0; x < X; ++x)
      for (int y = 0; y < Y; ++y) {
        uint32_t top = 0;
        for (int z = Z - 1; z >= 0 && !top; --z) top = labels[(size_t(x) * Y + y) * Z + z];
        img(cv::Rect(x * s, (Y - 1 - y) * s, s, s)).setTo(class_colour(top));
      }
    EP_RETURN_IF_ERROR(io::write_png_bgr8(path, img.data, uint32_t(img.cols), uint32_t(img.rows), img.step));
  } catch (const cv::Exception& e) {
    return Status::error(StatusCode::kIoError, "writing '%s': %s", path.c_str(), e.what());
  }
  return Status::ok();
}

// ASCII PLY: one vertex per occupied cell centre, coloured by class, with its label.
Status write_ply(const std::string& path, const perception::OccupancyGrid& g, std::span<const uint8_t> labels) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) return Status::error(StatusCode::kIoError, "cannot write '%s'", path.c_str());
  size_t n = 0;
  for (uint8_t l : labels) n += l != 0;
  std::fprintf(f,
               "ply\nformat ascii 1.0\ncomment occupied cells of a %ux%ux%u grid, %.3f m, min corner %.3f %.3f %.3f\n"
               "element vertex %zu\nproperty float x\nproperty float y\nproperty float z\n"
               "property uchar red\nproperty uchar green\nproperty uchar blue\nproperty uchar label\nend_header\n",
               g.shape[0], g.shape[1], g.shape[2], g.cell_size, g.origin[0], g.origin[1], g.origin[2], n);
  for (uint32_t x = 0; x < g.shape[0]; ++x)
    for (uint32_t y = 0; y < g.shape[1]; ++y)
      for (uint32_t z = 0; z < g.shape[2]; ++z) {
        const uint8_t l = labels[(size_t(x) * g.shape[1] + y) * g.shape[2] + z];
        if (!l) continue;
        const cv::Vec3b c = class_colour(l);
        std::fprintf(f, "%.4f %.4f %.4f %u %u %u %u\n", g.origin[0] + g.cell_size * (x + 0.5f),
                     g.origin[1] + g.cell_size * (y + 0.5f), g.origin[2] + g.cell_size * (z + 0.5f), c[2], c[1], c[0], l);
      }
  const bool ok = std::fclose(f) == 0;
  return ok ? Status::ok() : Status::error(StatusCode::kIoError, "writing '%s' failed", path.c_str());
}

double mib(uint64_t b) { return double(b) / (1 << 20); }

int print_plan(const RunOptions& o, const perception::OccupancyCapacities& cap, const perception::OccupancyOptions& opt,
               perception::OccupancyMode mode) {
  Expected<model::HyperTable> hyper = Status(StatusCode::kInternal, "unset");
  std::unique_ptr<model::ModelFile> file;
  if (o.model.rfind("definition:", 0) == 0) {
    hyper = model::read_definition_hyper(o.model.substr(11), "occupancy");
  } else {
    auto m = model::ModelFile::open(o.model);
    if (!m) return fail("model", m.status());
    file = std::make_unique<model::ModelFile>(std::move(m).value());
    hyper = file->hyper();
  }
  if (!hyper) return fail("model", hyper.status());
  auto ctx = vk::Context::create(vk::options_from_environment());
  if (!ctx) return fail("Vulkan", ctx.status());
  auto kernels = vk::KernelCache::create(**ctx);
  if (!kernels) return fail("Vulkan", kernels.status());
  auto plan = perception::OccupancyPredictor::plan(**ctx, **kernels, *hyper, mode, cap, opt);
  if (!plan) return fail("plan", plan.status());
  const vk::MemoryPlan& m = plan->memory;
  std::printf("occupancy memory plan (%s mode, %s weights, %u-view window) on %s\n",
              mode == perception::OccupancyMode::kMultiview ? "multiview" : "continuous", opt.fp16_weights ? "fp16" : "fp32",
              cap.window_views, (*ctx)->device_name().c_str());
  std::printf("  limits: %.0f MiB per allocation, %.0f MiB per storage binding\n", mib(m.max_allocation_bytes),
              mib(m.max_binding_bytes));
  std::printf("  %-12s %14s %8s %8s %18s\n", "category", "bytes", "MiB", "blocks", "largest tensor MiB");
  for (int c = 0; c < vk::kCategoryCount; ++c) {
    std::printf("  %-12s %14" PRIu64 " %8.1f %8u %18.1f\n", vk::category_name(vk::MemoryCategory(c)), m.footprint.bytes[c],
                mib(m.footprint.bytes[c]), m.footprint.blocks[c], mib(m.largest_tensor[c]));
  }
  std::printf("  %-12s %14" PRIu64 " %8.1f\n", "total", m.footprint.total(), mib(m.footprint.total()));
  std::printf("  activations without aliasing: %.1f MiB\n", mib(m.footprint.activations_unplanned_bytes));
  std::printf("  blocks:");
  for (const vk::PlannedBlock& b : m.blocks) std::printf(" %s %.1f MiB (%u);", vk::category_name(b.category), mib(b.bytes), b.tensors);
  std::printf("\n  %u tensors, %u dispatches, %" PRIu64 " bindings (largest %.1f MiB)\n", m.footprint.tensors,
              m.footprint.dispatches, m.bindings, mib(m.largest_binding));
  const char* parts[4] = {"image (ResNet-50 + FPN)", "sparse (MinkResNet-34)", "3D neck", "occupancy head"};
  for (int i = 0; i < 4; ++i) {
    std::printf("  weights %-24s %10.1f MiB", parts[i], mib(plan->weight_bytes[i]));
    if (plan->macs[i] > 0) std::printf("   %8.1f GMAC", plan->macs[i] * 1e-9);
    std::printf("\n");
  }
  std::printf("  host arena: %.1f MiB\n", mib(plan->host_bytes));
  return 0;
}

// The options' capacities and predictor options (the occupancy window defaults to 20 views).
void occupancy_settings(const RunOptions& o, perception::OccupancyMode* mode, perception::OccupancyCapacities* cap,
                        perception::OccupancyOptions* opt) {
  const bool multiview = o.pipeline.multiview();
  *mode = multiview ? perception::OccupancyMode::kMultiview : perception::OccupancyMode::kContinuous;
  cap->window_views = o.pipeline.window_given ? o.pipeline.window : 20;
  if (o.pipeline.voxels) cap->voxels = o.pipeline.voxels;
  else if (multiview) cap->voxels = cap->scene_points;
  opt->fp16_weights = o.task.fp16_weights;
  opt->recompute_image_volume = o.task.recompute_volume || o.pipeline.full_recompute;
  opt->dump = !o.output.dump.empty();
}

// The predictor with its writers: one JSON line buffer sized once, the PNG and PLY per answer.
class OccupancyTask : public Task {
 public:
  OccupancyTask(std::unique_ptr<perception::OccupancyPredictor> occ, const RunOptions& o)
      : occ_(std::move(occ)), png_(o.output.png), ply_(o.output.ply) {
    names_.assign(occ_->class_names().begin(), occ_->class_names().end());
    line_.resize(perception::occupancy_json_bytes(occ_->grid().cells(), names_));
  }
  Status open(const std::string& path) {
    for (const std::string* dir : {&png_, &ply_}) {
      std::error_code ec;
      if (!dir->empty()) std::filesystem::create_directories(*dir, ec);
      if (ec) return Status::error(StatusCode::kIoError, "cannot create '%s'", dir->c_str());
    }
    return sink_.open(path);
  }
  Status push(const perception::FrameInput& f) override { return occ_->push_frame(f); }
  Status finish() override { return occ_->finish(); }
  Status set_scene_points(std::span<const float> xyz) override { return occ_->set_scene_points(xyz); }
  Status write(uint64_t dropped, const AnswerExtras& x) override {
    const perception::OccupancyResult& a = occ_->answer();
    const perception::OccupancyGrid& g = occ_->grid();
    if (sink_.enabled()) {
      perception::StageLatency lat[24];
      size_t nl = 0;
      for (const perception::StageLatency& t : x.latency) lat[nl++] = t;
      for (const perception::StageTime& t : a.latency) {
        if (nl < 24) lat[nl++] = {t.name, t.ms};
      }
      const perception::OccupancyCounters& c = occ_->counters();
      perception::NamedCounter extra[10] = {{"frames_without_depth", c.frames_without_depth},
                                            {"points", a.points},
                                            {"voxels", a.voxels},
                                            {"occupied_cells", a.occupied},
                                            {"range_fallback", a.range_fallback ? 1u : 0u},
                                            {"dropped_points", c.dropped_points}};
      size_t ne = 6;
      for (const perception::NamedCounter& k : x.counters)
        if (ne < 10) extra[ne++] = k;
      perception::OccupancyAnswerJson j;
      j.frame = a.frame;
      if (a.has_timestamp) j.timestamp = a.timestamp;
      j.shape = g.shape;
      j.origin = g.origin;
      j.cell_size = g.cell_size;
      j.labels = a.labels;
      j.class_names = names_;
      j.latency_ms = std::span<const perception::StageLatency>(lat, nl);
      j.host_bytes = occ_->host_bytes();
      j.device_bytes = occ_->device_footprint().total();
      j.dropped_frames = dropped;
      j.refused_frames = c.refused_frames;
      j.voxel_overflow = c.voxel_overflow;
      j.extra_counters = std::span<const perception::NamedCounter>(extra, ne);
      j.extra_members = x.members;
      EP_ASSIGN_OR_RETURN(size_t n, perception::write_occupancy_json_line(j, line_));
      EP_RETURN_IF_ERROR(sink_.write(std::string_view(line_.data(), n)));
    }
    if (!png_.empty()) EP_RETURN_IF_ERROR(write_png(answer_file(png_, a.frame, "png"), g, a.labels));
    if (!ply_.empty()) EP_RETURN_IF_ERROR(write_ply(answer_file(ply_, a.frame, "ply"), g, a.labels));
    return Status::ok();
  }
  Status dump(const std::string& dir) override { return occ_->write_dump(dir); }
  void describe_answer(std::span<char> out) const override {
    const perception::OccupancyResult& a = occ_->answer();
    std::snprintf(out.data(), out.size(), "%u occupied cells, %u voxels", a.occupied, a.voxels);
  }
  uint64_t refused_frames() const override { return occ_->counters().refused_frames; }
  uint64_t device_bytes() const override { return occ_->device_footprint().total(); }
  vk::ProfileReport profile_report() const override { return occ_->profile_report(); }
  uint64_t host_bytes() const override { return occ_->host_bytes(); }

 private:
  std::unique_ptr<perception::OccupancyPredictor> occ_;
  std::string png_, ply_;
  std::vector<std::string_view> names_;
  std::vector<char> line_;
  AnswerSink sink_;
};

}  // namespace

int print_occupancy_plan(const RunOptions& o) {
  perception::OccupancyMode mode;
  perception::OccupancyCapacities cap;
  perception::OccupancyOptions opt;
  occupancy_settings(o, &mode, &cap, &opt);
  return print_plan(o, cap, opt, mode);
}

Expected<std::unique_ptr<Task>> make_occupancy_task(const RunOptions& o, vk::Context& ctx, vk::KernelCache& kernels,
                                                    const model::ModelFile& model, const drivers::SourceInfo& info,
                                                    bool given_points) {
  perception::OccupancyMode mode;
  perception::OccupancyCapacities cap;
  perception::OccupancyOptions opt;
  occupancy_settings(o, &mode, &cap, &opt);
  fit_to_source(cap, info);
  opt.explicit_points = given_points;
  EP_ASSIGN_OR_RETURN(auto occ, perception::OccupancyPredictor::create(ctx, kernels, model, mode, cap, opt));
  auto task = std::make_unique<OccupancyTask>(std::move(occ), o);
  EP_RETURN_IF_ERROR(task->open(o.output.out));
  return std::unique_ptr<Task>(std::move(task));
}

}  // namespace ep::cli
