// embodied::Perceptron over the continuous detector (perception/detector.h): the public types
// are turned into the pipeline's FrameInput and back, with every buffer sized in open().
#include "embodied/api/perceptron.h"

#include <algorithm>
#include <cstring>
#include <new>
#include <vector>

#include "embodied/core/process_memory.h"
#include "embodied/model/model_file.h"
#include "embodied/perception/detector.h"
#include "embodied/perception/model_source.h"
#include "embodied/vk/context.h"
#include "embodied/vk/kernel_cache.h"

namespace embodied {

using namespace ep;

namespace {

constexpr uint32_t kDefaultVoxels = 500000;
constexpr uint32_t kDefaultMaxBoxes = 1000;

std::array<double, 16> intrinsic_matrix(const Intrinsics& k) {
  return {k.fx, 0, k.cx, 0, 0, k.fy, k.cy, 0, 0, 0, 1, 0, 0, 0, 0, 1};
}

// Depth registered to the colour image: its intrinsics are the colour's, scaled to its size.
Intrinsics registered_depth_intrinsics(const Frame& f) {
  if (!f.width || !f.height) return f.colour_intrinsics;  // refused by the frame checks
  const double sx = double(f.depth_width) / f.width, sy = double(f.depth_height) / f.height;
  const Intrinsics& k = f.colour_intrinsics;
  return {k.fx * sx, k.fy * sy, k.cx * sx, k.cy * sy};
}

// A capacity of 0 takes the model's hyper-parameter `key`.
Status resolve_from_model(uint32_t* value, const model::ModelFile& m, const char* key) {
  if (*value) return Status::ok();
  EP_ASSIGN_OR_RETURN(const int64_t v, m.get_int(key));
  if (v < 1 || v > int64_t(1) << 30) return Status::error(StatusCode::kCorruptData, "model %s = %lld", key, (long long)v);
  *value = uint32_t(v);
  return Status::ok();
}

Status resolve(Capacities* c, const model::ModelFile& m) {
  EP_RETURN_IF_ERROR(resolve_from_model(&c->views, m, "mode.continuous.n_views"));
  EP_RETURN_IF_ERROR(resolve_from_model(&c->points_per_frame, m, "points.per_view"));
  if (!c->voxels) c->voxels = kDefaultVoxels;
  if (!c->max_boxes) c->max_boxes = kDefaultMaxBoxes;
  if (!c->depth_width && !c->depth_height) {
    c->depth_width = c->image_width;
    c->depth_height = c->image_height;
  }
  if (!c->image_width || !c->image_height || !c->depth_width || !c->depth_height) {
    return Status::error(StatusCode::kInvalidArgument, "capacities: image %ux%u, depth %ux%u: sizes must not be 0",
                         c->image_width, c->image_height, c->depth_width, c->depth_height);
  }
  return Status::ok();
}

Counters public_counters(const perception::FrameCounters& c) {
  return {c.frames, c.refused_frames, c.frames_without_depth, c.voxel_overflow, c.voxels_evicted};
}

// Runs `f`, turning an exception (the standard library's, out of memory) into a Status.
template <class F>
auto no_throw(const char* what, F&& f) noexcept -> decltype(f()) {
  try {
    return f();
  } catch (const std::bad_alloc&) {
    return Status::error(StatusCode::kOutOfMemory, "%s: out of host memory", what);
  } catch (const std::exception& e) {
    return Status::error(StatusCode::kInternal, "%s: %s", what, e.what());
  } catch (...) {
    return Status::error(StatusCode::kInternal, "%s: unknown exception", what);
  }
}

}  // namespace

struct Perceptron::Impl {
  // Declared in destruction order's reverse: the detector goes before the kernels, the
  // kernels before the context, the model last.
  model::ModelFile model;
  std::unique_ptr<vk::Context> ctx;
  std::unique_ptr<vk::KernelCache> kernels;
  std::unique_ptr<perception::Detector> detector;
  Capacities capacities;
  std::vector<uint8_t> bgr;  // an RGB frame's colour, swapped into the detector's order
  std::vector<Box> boxes;
  Answer answer;
  int64_t next_index = 0;
  uint64_t compiler_code_released = 0;

  explicit Impl(model::ModelFile m) : model(std::move(m)) {}
  ~Impl() {
    if (ctx) ctx->unseal_for_teardown();
    detector.reset();
    kernels.reset();
    ctx.reset();
  }

  Status push(const Frame& f);
  perception::FrameInput to_input(const Frame& f);
  void update_answer();
};

perception::FrameInput Perceptron::Impl::to_input(const Frame& f) {
  perception::FrameInput in;
  in.bgr = f.colour;
  in.width = f.width;
  in.height = f.height;
  in.stride = f.colour_stride ? f.colour_stride : size_t(f.width) * 3;
  // RGB goes through the buffer planned for the largest image; a larger one is handed on as
  // it is, for the detector to refuse and count.
  if (f.colour && f.format == PixelFormat::kRgb8 && f.width <= capacities.image_width &&
      f.height <= capacities.image_height && in.stride >= size_t(f.width) * 3) {
    for (uint32_t y = 0; y < f.height; ++y) {
      const uint8_t* s = f.colour + in.stride * y;
      uint8_t* d = bgr.data() + size_t(f.width) * 3 * y;
      for (uint32_t x = 0; x < f.width; ++x) {
        d[3 * x] = s[3 * x + 2];
        d[3 * x + 1] = s[3 * x + 1];
        d[3 * x + 2] = s[3 * x];
      }
    }
    in.bgr = bgr.data();
    in.stride = size_t(f.width) * 3;
  }
  in.depth = f.depth;
  in.depth_width = f.depth_width;
  in.depth_height = f.depth_height;
  in.depth_shift = f.depth_units_per_metre;
  in.invalid_depth = f.invalid_depth;
  in.cam2img = intrinsic_matrix(f.colour_intrinsics);
  in.depth_cam2img = intrinsic_matrix(f.depth_intrinsics.fx == 0 ? registered_depth_intrinsics(f) : f.depth_intrinsics);
  in.cam2global = f.camera_to_world;
  in.timestamp = f.timestamp;
  in.has_timestamp = true;
  in.index = next_index;
  return in;
}

Status Perceptron::Impl::push(const Frame& f) {
  // The detector checks the frame (frame_checks.h) and counts a refusal.
  const Status s = detector->push_frame(to_input(f));
  if (s.is_ok()) {
    // Pipelines compile at their first dispatch: what start-up left on the heap, and the
    // compiler's code pages, go once, after the first answer.
    if (next_index++ == 0) {
      ep::release_freed_heap();
      compiler_code_released = ep::release_compiler_code();
    }
    update_answer();
  } else {
    answer.counters = public_counters(detector->counters());
  }
  return s;
}

void Perceptron::Impl::update_answer() {
  const perception::DetectionResult& r = detector->answer();
  const size_t n = std::min(r.boxes.size(), boxes.size());
  for (size_t i = 0; i < n; ++i) boxes[i] = {r.boxes[i].box, r.boxes[i].label, r.boxes[i].score};
  answer.frame = r.frame;
  answer.timestamp = r.timestamp;
  answer.boxes = boxes.data();
  answer.box_count = n;
  answer.dropped_boxes = r.dropped_boxes + uint32_t(r.boxes.size() - n);
  answer.points = r.points;
  answer.voxels = r.voxels;
  answer.counters = public_counters(detector->counters());
}

Perceptron::Perceptron(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Perceptron::~Perceptron() = default;

Expected<std::unique_ptr<Perceptron>> Perceptron::open(const std::string& model_path, const Options& options) {
  return no_throw("opening the perceptron", [&]() -> Expected<std::unique_ptr<Perceptron>> {
    auto m = model::ModelFile::open(model_path);
    if (!m) return m.status().with_context("model %s", model_path.c_str());
    if (m->kind() != model::ModelKind::kDetection) {
      return Status::error(StatusCode::kInvalidArgument, "model %s is a %s model, not a detection model",
                           model_path.c_str(), model::model_kind_name(m->kind()));
    }
    auto impl = std::make_unique<Impl>(std::move(m).value());
    Capacities& c = impl->capacities;
    c = options.capacities;
    EP_RETURN_IF_ERROR(resolve(&c, impl->model));

    vk::ContextOptions co;
    co.device_name = options.device;
    co.enable_validation = options.validation;
    auto ctx = vk::Context::create(co);
    if (!ctx) return ctx.status().with_context("Vulkan");
    impl->ctx = std::move(ctx).value();
    auto kernels = vk::KernelCache::create(*impl->ctx);
    if (!kernels) return kernels.status().with_context("Vulkan");
    impl->kernels = std::move(kernels).value();

    perception::DetectorCapacities dc;
    dc.window_views = c.views;
    dc.image_width = c.image_width;
    dc.image_height = c.image_height;
    dc.depth_width = c.depth_width;
    dc.depth_height = c.depth_height;
    dc.points_per_frame = c.points_per_frame;
    dc.voxels = c.voxels;
    dc.max_boxes = c.max_boxes;
    perception::DetectorOptions dopt;
    dopt.max_output_boxes = c.max_boxes;
    dopt.map_radius = options.map_radius;
    auto det = perception::Detector::create(*impl->ctx, *impl->kernels, impl->model,
                                            perception::DetectionMode::kContinuous, dc, dopt);
    if (!det) return det.status().with_context("detector");
    impl->detector = std::move(det).value();

    impl->bgr.resize(size_t(c.image_width) * c.image_height * 3);
    impl->boxes.resize(c.max_boxes);
    impl->answer.boxes = impl->boxes.data();
    // The weights are on the device: the file's pages need not stay resident.
    impl->model.release_pages();
    // Start-up ends: a Vulkan creation from here on is refused and counted.
    impl->ctx->seal();
    return std::unique_ptr<Perceptron>(new Perceptron(std::move(impl)));
  });
}

Status Perceptron::push(const Frame& frame) {
  return no_throw("push", [&] { return impl_->push(frame); });
}

const Answer& Perceptron::answer() const { return impl_->answer; }
const Capacities& Perceptron::capacities() const { return impl_->capacities; }
size_t Perceptron::class_count() const { return impl_->detector->class_names().size(); }

const char* Perceptron::class_name(uint32_t label) const {
  const std::vector<std::string>& names = impl_->detector->class_names();
  return label < names.size() ? names[label].c_str() : "";
}

const char* Perceptron::device_name() const { return impl_->ctx->device_name().c_str(); }

Footprint Perceptron::footprint() const {
  const vk::CreationCounts c = impl_->ctx->creation_counts();
  return {impl_->detector->device_footprint().total(), impl_->detector->host_bytes(), c.objects, c.allocations,
          c.refused, impl_->compiler_code_released};
}

}  // namespace embodied
