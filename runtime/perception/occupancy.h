// Semantic occupancy of the Embodied Perceptron on the device: RGB-D frames with poses in, a
// 40 x 40 x 16 grid of 0.16 m cells over [-3.2, 3.2] x [-3.2, 3.2] x [-0.78, 1.78] m of the
// axis-aligned frame out, each cell one of 81 classes (0 = empty).
//
//   auto occ = OccupancyPredictor::create(ctx, kernels, model, OccupancyMode::kContinuous, capacities, options);
//   occ->push_frame(frame);          // continuous: one answer per frame
//   occ->answer().labels;            // uint8 [x][y][z], z fastest
//
// Per frame (continuous): ResNet-50 + FPN P2 on the new view only; every cell centre projected
// into that view, its nearest sample and validity added to per-cell running sums and counts
// (the official averaging, border quirk included) over a window of the last N views (when a view
// leaves the window the sums are rebuilt from the views that remain); the frame's in-range points (strict
// range filter; all points while fewer than 100 of them are in range) inserted into the
// persistent 2.5 mm voxel set; MinkResNet-34 on the set, its 16 cm level densified; the
// [image, points] volume through the 3D neck and the occupancy head, argmax. Multi-view mode
// stores every pushed view and answers once for the set (finish()), its points (the views', or
// the scene's given ones: set_scene_points()) range-filtered and sampled to `scene_points` as the
// reference does (tools/reference/NOTES.md section 9).
//
// Memory: everything is planned at create() from OccupancyCapacities; push_frame() makes no
// heap or Vulkan allocation. plan() computes the same memory plan without allocating (for a
// model larger than the device). Frames are checked as the detector checks them.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/model/hyper_table.h"
#include "embodied/model/model_file.h"
#include "embodied/perception/frame_capacities.h"
#include "embodied/perception/frame_counters.h"
#include "embodied/perception/frame_input.h"
#include "embodied/perception/latency_log.h"
#include "embodied/perception/pipeline_mode.h"
#include "embodied/vk/context.h"
#include "embodied/vk/graph.h"
#include "embodied/vk/kernel_cache.h"

namespace ep::perception {

// The front end's capacities (perception/frame_capacities.h) with the occupancy defaults: 20
// views in the image volume, 400 000 rows of the 2.5 mm voxel set.
struct OccupancyCapacities : FrameCapacities {
  OccupancyCapacities() {
    window_views = 20;
    voxels = 400000;
  }
};

struct OccupancyOptions {
  bool explicit_points = false;  // frames bring their points; depth is not unprojected
  bool fp16_weights = false;     // the 3D neck and head weights stored as halves (fp32 arithmetic)
  bool recompute_image_volume = false;  // continuous: rebuild the sums from every window view each
                                        // frame instead of adding / evicting one (for benchmarks)
  bool dump = false;             // keep the intermediate tensors for write_dump()
};

struct OccupancyGrid {
  std::array<uint32_t, 3> shape = {40, 40, 16};
  std::array<float, 3> origin = {-3.2f, -3.2f, -0.78f};  // the grid's min corner
  float cell_size = 0.16f;
  uint64_t cells() const { return uint64_t(shape[0]) * shape[1] * shape[2]; }
};

struct OccupancyResult {
  int64_t frame = -1;
  double timestamp = 0;
  bool has_timestamp = false;
  std::span<const uint8_t> labels;  // [x][y][z], z fastest; 0 = empty
  uint32_t occupied = 0;            // cells with a label other than 0
  std::span<const StageTime> latency;
  uint32_t points = 0;              // points inserted this answer (after the range filter)
  uint32_t voxels = 0;              // rows of the 2.5 mm voxel set
  bool range_fallback = false;      // fewer than 100 points in range: all points were used
};

struct OccupancyCounters : FrameCounters {
  uint64_t dropped_points = 0;      // multiview: points beyond the host buffer of the pushed views
};

// The memory plan of a predictor that was not created (plan()).
struct OccupancyPlan {
  vk::MemoryPlan memory;
  uint64_t host_bytes = 0;          // the host arena
  uint64_t weight_bytes[4] = {};    // image (ResNet + FPN), sparse, neck, head: as stored
  double macs[4] = {};              // per answer: image (one view), sparse (not counted: data-dependent), neck, head
};

class OccupancyPredictor {
 public:
  static Expected<std::unique_ptr<OccupancyPredictor>> create(vk::Context& ctx, vk::KernelCache& kernels,
                                                              const model::ModelFile& model, OccupancyMode mode,
                                                              const OccupancyCapacities& capacities,
                                                              const OccupancyOptions& options);
  // Plans without allocating or reading weights: the model is given by its hyper-parameters
  // (a model file's, or a model definition's variant) and the tensor shapes they imply.
  static Expected<OccupancyPlan> plan(vk::Context& ctx, vk::KernelCache& kernels, const model::HyperTable& hyper,
                                      OccupancyMode mode, const OccupancyCapacities& capacities,
                                      const OccupancyOptions& options);
  ~OccupancyPredictor();

  // Continuous: runs the network and makes an answer. Multiview: stores the view.
  Status push_frame(const FrameInput& frame);
  // Multiview: the answer for the views pushed since the last finish().
  Status finish();
  // Multiview: the whole scene's points (xyz rows, axis-aligned; a manifest's "points") for the
  // next finish(), in place of the views' points (no unprojection); the model's range filter and
  // sample apply to them as to the views' (tools/reference/NOTES.md 9.3). An empty span goes back
  // to the views' points. More rows than the multi-view point buffer (window views x points per
  // frame) are refused (kCapacityExceeded), a non-finite value too; a refusal changes nothing.
  Status set_scene_points(std::span<const float> xyz);
  const OccupancyResult& answer() const;
  const OccupancyCounters& counters() const;
  const std::vector<std::string>& class_names() const;
  const OccupancyGrid& grid() const;

  const vk::Footprint& device_footprint() const;
  // GPU time per stage and kernel (vk::ContextOptions::profile_dispatches); empty when off.
  vk::ProfileReport profile_report() const;
  uint64_t host_bytes() const;
  double neck_macs() const;
  // Writes the last answer's intermediate tensors (docs/dump-names.md, occupancy) under `dir`.
  Status write_dump(const std::string& dir) const;

  struct Impl;

 private:
  explicit OccupancyPredictor(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ep::perception
