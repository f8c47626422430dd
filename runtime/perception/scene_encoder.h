// The scene front end shared by the detector and the grounder: RGB-D frames with poses in,
// the four fused sparse feature levels out (MinkResNet34 on the 1 cm voxels, each level
// concatenated with its image features averaged over the views, the official way).
//
// Continuous mode keeps an incremental voxel feature volume: each frame runs the image encoder
// on the new view only, inserts its points into the persistent voxel set, and updates per-voxel
// image sums and valid-view counts from a window of the last N views' feature maps (when a view
// leaves the window the sums are rebuilt from the views that remain); the sparse backbone is recomputed
// on the current set. Multi-view mode stores every pushed view and computes the levels once
// for the set (finish()).
//
// Use: load() plans the networks and state in the owner's GraphBuilder; record() records the
// segments, calling back where the owner's network (a head, a neck) reads the fused levels;
// after the owner built the graph, attach() takes the host memory from the owner's arena and
// runs the start-up segment. push_frame() / finish() then run with no heap or Vulkan allocation.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "embodied/core/host_arena.h"
#include "embodied/model/model_file.h"
#include "embodied/nets/mink_resnet.h"
#include "embodied/nets/resnet.h"
#include "embodied/nets/tensor_source.h"
#include "embodied/nets/weight_store.h"
#include "embodied/ops/row_carry.h"
#include "embodied/ops/view_fusion.h"
#include "embodied/perception/depth_staging.h"
#include "embodied/perception/frame_capacities.h"
#include "embodied/perception/frame_checks.h"
#include "embodied/perception/frame_counters.h"
#include "embodied/perception/frame_input.h"
#include "embodied/perception/image_staging.h"
#include "embodied/perception/latency_log.h"
#include "embodied/perception/pipeline_mode.h"
#include "embodied/perception/view_window.h"
#include "embodied/perception/voxel_set.h"
#include "embodied/vk/graph.h"

namespace ep::perception {

constexpr uint32_t kInputSize = 480;
constexpr uint32_t kCountWords = 512;

struct SceneOptions {
  DetectionMode mode = DetectionMode::kContinuous;
  FrameCapacities cap;
  bool explicit_points = false;  // frames bring their points; depth is not unprojected
  bool dump = false;             // keep the intermediate tensors for write_dump()
  float voxel_size = 0.01f;
  // Continuous: the rolling map keeps the voxels within this many metres of the camera (0: no
  // distance rule); the oldest go first whenever the set could not take one more frame.
  float map_radius = 0.f;
  // Continuous: the window's image sums are rebuilt from every window view each frame instead
  // of carried over and updated by the view that entered and the one that left.
  bool full_recompute = false;
  std::array<float, 3> mean = {123.675f, 116.28f, 103.53f}, std = {58.395f, 57.12f, 57.375f};
};

// Reads image.mean / image.std and voxel_size from a model file into `o`.
Status scene_options_from_model(const model::ModelFile& model, SceneOptions* o);

class SceneEncoder {
 public:
  SceneEncoder() = default;
  SceneEncoder(const SceneEncoder&) = delete;
  SceneEncoder& operator=(const SceneEncoder&) = delete;

  Status load(vk::GraphBuilder& g, nets::WeightStore& store, const nets::TensorSource& src, nets::CountSlots& slots,
              const SceneOptions& options);
  // Records the segments (start-up, then frame or view + answer); `network` records the
  // owner's network on fused() in the segment that produces them.
  Status record(vk::GraphBuilder& g, const std::function<Status()>& network);
  size_t host_bytes() const;  // what attach() takes from the arena
  Status attach(vk::Graph& graph, HostArena& arena);

  const std::array<nets::SparseTensor, 4>& fused() const { return fused_levels_; }
  vk::TensorId counts() const { return counts_; }
  vk::Graph& graph() const { return *graph_; }

  // Continuous: validates and stages the frame and runs the frame segment (the owner's network
  // included), then reads the counters. Multiview: runs the view segment (the answer comes with
  // finish()). A refused frame changes nothing and is counted.
  Status push_frame(const FrameInput& f);
  // Multiview: the levels (and the owner's network) for the views pushed since the last finish().
  Status finish();
  // Multiview: the whole scene's points (xyz rows in the axis-aligned frame, a manifest's
  // "points") for the next finish(), used exactly as given in place of the views' points: no
  // unprojection, no sampling. An empty span goes back to the views' points. More rows than the
  // scene capacity are refused (kCapacityExceeded), a non-finite value too; a refusal changes
  // nothing.
  Status set_scene_points(std::span<const float> xyz);
  bool scene_points_given() const { return scene_points_given_; }
  bool continuous() const { return opt_.mode == DetectionMode::kContinuous; }
  uint32_t views_pushed() const { return window_.views_pushed(); }

  // After push_frame (continuous) or finish(): the device counters, the answer's frame.
  std::span<const uint32_t> counts_host() const { return counts_host_; }
  Status read_counts();
  int64_t answer_frame() const { return answer_frame_; }
  bool answer_has_timestamp() const { return answer_has_timestamp_; }
  double answer_timestamp() const { return answer_timestamp_; }
  uint32_t points() const { return counts_host_[voxels_.points_index()]; }
  uint32_t voxels() const { return counts_host_[voxels_.rows().count_index]; }
  uint32_t overflow() const { return counts_host_[voxels_.counters().overflow]; }
  uint32_t evicted() const { return continuous() ? counts_host_[voxels_.evicted_index()] : 0; }  // this frame
  // Rows of the backbone's sets (strides 2..64) this answer, and whether it recomputed them
  // (continuous: only when the voxel set changed; multi-view: always).
  uint64_t backbone_rows() const;
  bool backbone_recomputed() const { return !continuous() || backbone_recomputed_; }

  // Per-answer latency entries (host input, device, then what the owner adds).
  void add_latency(const char* name, double ms) { latency_.add(name, ms); }
  void add_stage_timings();  // the timed stages of the segment that made the answer
  void add_latency_total() { latency_.add_total(); }
  std::span<const StageTime> latency() const { return latency_.entries(); }

  FrameCounters& counters() { return counters_; }
  const FrameCounters& counters() const { return counters_; }
  const SceneOptions& options() const { return opt_; }
  const nets::ResNet& resnet() const { return *resnet_; }
  const nets::MinkResNet& mink() const { return *mink_; }
  const nets::SparseTensor& voxel_set() const { return voxels_.rows(); }  // the 1 cm voxels (rows xyz + feats)

  // The input voxels, sparse levels and fusion of the last answer (docs/dump-names.md).
  Status write_dump(const std::string& dir) const;
  // Tests (options.dump): the fused levels of the last answer, rows in device order.
  struct LevelRows {
    std::vector<int32_t> coords;  // [rows][3]
    std::vector<float> feats;     // [rows][channels]
    uint32_t channels = 0;
  };
  Expected<std::array<LevelRows, 4>> debug_fused_levels() const;

 private:
  struct FusionLevel {
    ops::ViewFusionLevel level;
    vk::TensorId sums = vk::kNoTensor, views = vk::kNoTensor;
    ops::RowCarryBuffers carry;  // continuous, incremental: the sums follow the level's rows
    vk::TensorId window = vk::kNoTensor;  // the window slots' feature maps, one tensor
    vk::View fused;
    // dump copies
    vk::TensorId dump_coords = vk::kNoTensor, dump_sparse = vk::kNoTensor, dump_fused = vk::kNoTensor;
  };
  // A frame's derived values, computed (and checked) before anything is written.
  struct PreparedFrame {
    std::array<float, 16> projection{};
    ops::DepthPointsParamBlock depth{};
    std::array<float, 3> camera{};  // the camera centre in the aligned world
  };
  // Checks a frame and derives its parameters; writes nothing (a refusal changes no state).
  Status prepare_frame(const FrameInput& f, PreparedFrame* p) const;
  // Writes the prepared frame into the staging buffers and the window.
  Status stage_frame(const FrameInput& f, const PreparedFrame& p, ViewWindow::Step step);

  SceneOptions opt_;
  nets::ResNetSpec resnet_spec_;
  std::unique_ptr<nets::ResNet> resnet_;
  std::unique_ptr<nets::MinkResNet> mink_;
  std::array<FusionLevel, 4> fusion_;
  std::array<nets::SparseTensor, 4> fused_levels_;
  VoxelSet voxels_;  // the 1 cm voxel set
  ImageStaging image_;
  DepthStaging depth_;
  FrameGate gate_;
  ViewWindow window_;  // views pushed: since the last answer (multiview) or ever (continuous)

  vk::Graph* graph_ = nullptr;
  uint32_t seg_init_ = 0, seg_frame_ = 0, seg_backbone_ = 0, seg_scene_ = 0, seg_view_ = 0, seg_answer_ = 0;
  bool backbone_valid_ = false;       // continuous: the backbone's kept outputs are of the current set
  bool backbone_recomputed_ = false;  // continuous: the last frame ran the backbone
  vk::TensorId points_in_ = vk::kNoTensor, frame_words_ = vk::kNoTensor;
  vk::TensorId view_params_ = vk::kNoTensor, counts_ = vk::kNoTensor;
  uint32_t c_depth_chunks_ = 0, c_depth_valid_ = 0, c_zero_ = 0;
  std::array<uint32_t, 4> c_old_rows_{};

  std::span<float> host_points_;  // multiview: the points of the pushed views
  uint32_t host_point_count_ = 0;
  bool scene_points_given_ = false;  // multiview: the staged points are the scene's, as given
  uint32_t given_point_count_ = 0;
  std::span<uint32_t> counts_host_;
  LatencyLog latency_;
  FrameCounters counters_;
  int64_t answer_frame_ = -1;
  bool answer_has_timestamp_ = false;
  double answer_timestamp_ = 0;
};

}  // namespace ep::perception
