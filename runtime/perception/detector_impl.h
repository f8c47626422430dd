// Internal state of perception::Detector (runtime/perception/detector*.cpp only).
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "core/host_arena.h"
#include "nets/fcaf3d_head.h"
#include "nets/mink_resnet.h"
#include "nets/resnet.h"
#include "ops/depth_points.h"
#include "ops/view_fusion.h"
#include "perception/detector.h"
#include "perception/rotated_nms.h"

namespace ep::perception {

constexpr uint32_t kInputSize = 480;
constexpr uint32_t kCountWords = 512;

struct FusionLevel {
  ops::ViewFusionLevel level;
  vk::TensorId sums = vk::kNoTensor, views = vk::kNoTensor;
  std::vector<vk::TensorId> slots;  // one feature map per window slot
  vk::View fused;
  nets::SparseTensor fused_tensor;
  // dump copies
  vk::TensorId dump_coords = vk::kNoTensor, dump_sparse = vk::kNoTensor, dump_fused = vk::kNoTensor;
};

struct LevelReadback {  // host copies of one head level's nms_pre rows
  std::span<int32_t> coords;
  std::span<float> pred;
  std::span<uint32_t> source;
  std::span<uint32_t> order;
  std::span<float> key;
};

// A frame's derived values, computed (and checked) before anything is written.
struct PreparedFrame {
  std::array<float, 16> projection{};
  ops::DepthPointsParamBlock depth{};
};

struct Detector::Impl {
  vk::Context* ctx = nullptr;
  vk::KernelCache* kernels = nullptr;
  DetectionMode mode = DetectionMode::kContinuous;
  DetectorCapacities cap;
  DetectorOptions opt;

  // From the model file.
  float voxel_size = 0.01f;
  uint32_t classes = 0, nms_pre = 1000, prune_budget = 0;
  float score_thr = 0.01f;
  double iou_thr = 0.5;
  std::vector<std::string> names;
  std::array<float, 3> mean{}, std{};

  // Networks.
  nets::ResNetSpec resnet_spec;
  std::unique_ptr<nets::ResNet> resnet;
  std::unique_ptr<nets::MinkResNet> mink;
  std::unique_ptr<nets::Fcaf3dHead> head;
  ops::DepthPointsConfig depth_cfg;

  // Graph.
  std::unique_ptr<vk::Graph> graph;
  uint32_t seg_init = 0, seg_frame = 0, seg_view = 0, seg_answer = 0;
  vk::TensorId image_words = vk::kNoTensor;     // staging: 480x480 BGR8
  vk::TensorId depth_words = vk::kNoTensor;     // staging: raw depth
  vk::TensorId depth_params = vk::kNoTensor;    // staging: DepthPointsParamBlock
  vk::TensorId points_in = vk::kNoTensor;       // staging: explicit / scene points (vec4)
  vk::TensorId points_out = vk::kNoTensor;      // staging: the device's points (multiview read-back)
  vk::TensorId frame_words = vk::kNoTensor;     // staging: per-frame counters copied into counts
  vk::TensorId view_params = vk::kNoTensor;     // staging: ops/view_fusion parameter block
  vk::TensorId counts = vk::kNoTensor;          // state: the device counters
  nets::SparseTensor l0;                        // the 1 cm voxel set
  uint32_t c_points = 0, c_new = 0, c_base = 0, c_overflow = 0, c_depth_chunks = 0, c_depth_valid = 0, c_zero = 0;
  std::array<uint32_t, 4> c_old_rows{};
  std::array<FusionLevel, 4> fusion;

  // Host memory (one arena) and the answer.
  HostArena arena;
  std::span<float> host_points;  // multiview: the points of the pushed views
  uint32_t host_point_count = 0;
  std::array<LevelReadback, 4> readback;
  std::span<uint32_t> counts_host;
  std::span<float> cand_boxes, cand_scores;
  std::span<uint32_t> cand_level, cand_row;
  uint32_t candidates = 0;
  std::span<float> out_boxes, out_scores;
  std::span<uint32_t> out_labels, out_candidates;
  std::span<DetectionBox> boxes;
  std::span<std::byte> nms_memory;
  NmsCapacity nms_capacity;
  std::array<StageTime, 16> latency{};
  uint32_t latency_count = 0;
  DetectionResult answer;
  DetectorCounters counters;

  // Window bookkeeping.
  std::vector<ops::ViewSlotParams> slot_params;
  std::vector<int64_t> slot_frame;
  uint32_t views_pushed = 0;  // since the last answer (multiview) or ever (continuous)
  bool have_timestamp = false;
  double last_timestamp = 0;

  Status build(const model::ModelFile& model);
  // Checks a frame and derives its parameters; writes nothing (a refusal changes no state).
  Status prepare_frame(const FrameInput& f, PreparedFrame* p) const;
  // Writes the prepared frame into the staging buffers and the window bookkeeping.
  Status stage_frame(const FrameInput& f, const PreparedFrame& p, uint32_t slot, uint32_t evict);
  Status post_process(int64_t frame, const FrameInput* f);
};

}  // namespace ep::perception
