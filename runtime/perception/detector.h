// The 3D detector of the Embodied Perceptron on the device: RGB-D frames with poses in, 9-DoF
// boxes of the model's classes out, in the axis-aligned world frame.
//
//   auto det = Detector::create(ctx, kernels, model, DetectionMode::kContinuous, capacities, options);
//   det->push_frame(frame);            // continuous: one answer per frame
//   det->answer();                     // the latest answer (boxes, counters, latency)
//
// Continuous mode keeps an incremental voxel feature volume: each frame runs the image encoder
// on the new view only, inserts its points into the persistent voxel set, and updates per-voxel
// image sums and valid-view counts from a window of the last N views' feature maps (when a view
// leaves the window the sums are rebuilt from the views that remain); the sparse backbone and the head
// are recomputed on the current set (the network has no recurrent state). Multi-view mode stores
// every pushed view and answers once for the set (finish()).
//
// Memory: everything is planned at create() from DetectorCapacities; push_frame() makes no heap
// or Vulkan allocation. A frame with a bad pose (not finite, not rigid), an image larger than
// planned or a timestamp going backwards is refused with a status and changes nothing; a frame
// without valid depth is accepted (its image is fused, it adds no points) and counted.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "embodied/core/status.h"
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

// The scene front end's capacities (perception/frame_capacities.h) and the head's.
struct DetectorCapacities : FrameCapacities {
  uint32_t head_rows = 200000;        // cap on the head's generated and united rows per level
  // Boxes one answer can hold; 0 = the worst case, every class of every nms_pre candidate
  // (4 levels x nms_pre x classes). Beyond it the best are kept and the rest counted.
  uint32_t max_boxes = 0;
};

struct DetectorOptions {
  bool explicit_points = false;  // frames bring their points (a manifest's); depth is not unprojected
  bool keep_pitch_roll = false;  // output the decoded pitch and roll instead of the official zeros
  uint32_t max_output_boxes = 0xFFFFFFFFu;  // an answer keeps the best this many (the rest counted)
  bool dump = false;             // keep the intermediate tensors for write_dump()
  // The head's pruning budget; 0 = the mode's value from the model file. Benchmarks emulating
  // the official continuous mode with a multi-view answer set the continuous budget here.
  uint32_t prune_budget = 0;
  // Continuous: the rolling map's radius in metres around the camera (0: none; the oldest
  // voxels still go when the set could not take another frame), see perception/voxel_set.h.
  float map_radius = 0.f;
  // Continuous: recompute every row each frame (the reference the incremental path equals).
  bool full_recompute = false;
};

struct DetectionBox {
  std::array<float, 9> box;  // centre, size, ZXY Euler (alpha, beta, gamma)
  uint32_t label = 0;
  float score = 0;
};

struct DetectionResult {
  int64_t frame = -1;
  double timestamp = 0;
  bool has_timestamp = false;
  std::span<const DetectionBox> boxes;
  uint32_t dropped_boxes = 0;       // kept by NMS, beyond max_output_boxes / max_boxes
  std::span<const StageTime> latency;
  uint32_t points = 0;              // points fed to the network this answer
  uint32_t voxels = 0;              // rows of the 1 cm voxel set
  std::array<uint32_t, 4> head_rows{};  // rows of each head level (strides 8..64) before nms_pre
  // Rows of the sparse levels this answer (the backbone's sets at strides 2..64 and the head's
  // levels) and how many of them were recomputed (the backbone's are kept while the voxel set
  // does not change).
  uint64_t rows_total = 0, rows_recomputed = 0;
};

class Detector {
 public:
  static Expected<std::unique_ptr<Detector>> create(vk::Context& ctx, vk::KernelCache& kernels,
                                                    const model::ModelFile& model, DetectionMode mode,
                                                    const DetectorCapacities& capacities, const DetectorOptions& options);
  ~Detector();

  // Continuous: runs the network and makes an answer. Multiview: stores the view.
  Status push_frame(const FrameInput& frame);
  // Multiview: the answer for the views pushed since the last finish().
  Status finish();
  // Multiview: the whole scene's points (xyz rows, axis-aligned; a manifest's "points") for the
  // next finish(), used exactly as given instead of the views' points (SceneEncoder).
  Status set_scene_points(std::span<const float> xyz);
  const DetectionResult& answer() const;
  const DetectorCounters& counters() const;
  const std::vector<std::string>& class_names() const;

  // Bytes planned on the device (per category) and on the host.
  const vk::Footprint& device_footprint() const;
  // GPU time per stage and kernel (vk::ContextOptions::profile_dispatches); empty when off.
  vk::ProfileReport profile_report() const;
  uint64_t host_bytes() const;
  // Copies the xyz of the voxel set's representatives (the points the network sees) into `out`
  // (3 floats per voxel); returns how many were copied.
  Expected<uint32_t> copy_voxel_points(std::span<float> out) const;
  // Writes the last answer's intermediate tensors (docs/dump-names.md) under `dir` (options.dump).
  Status write_dump(const std::string& dir) const;
  // Tests (options.dump): the last answer's fused levels (coordinates [rows][3], features
  // [rows][channels]), rows in device order.
  struct FusedLevel {
    std::vector<int32_t> coords;
    std::vector<float> feats;
    uint32_t channels = 0;
  };
  Expected<std::array<FusedLevel, 4>> debug_fused_levels() const;

  struct Impl;

 private:
  explicit Detector(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ep::perception
