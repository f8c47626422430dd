// Internal state of perception::OccupancyPredictor (runtime/perception/occupancy*.cpp only).
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "embodied/core/host_arena.h"
#include "embodied/nets/imvoxel_neck.h"
#include "embodied/nets/mink_resnet.h"
#include "embodied/nets/resnet.h"
#include "embodied/ops/view_fusion.h"
#include "embodied/perception/depth_staging.h"
#include "embodied/perception/frame_checks.h"
#include "embodied/perception/image_staging.h"
#include "embodied/perception/latency_log.h"
#include "embodied/perception/occupancy.h"
#include "embodied/perception/view_geometry.h"
#include "embodied/perception/view_window.h"
#include "embodied/perception/voxel_set.h"

namespace ep::perception {

constexpr uint32_t kOccInputSize = 480;
constexpr uint32_t kOccCountWords = 256;

// The model's grid and point rules (hyper-parameters; models/occupancy.json).
struct OccupancyRules {
  OccupancyGrid grid;
  std::array<float, 6> range{};        // point_cloud_range (strict filter), float32 comparisons
  std::array<double, 6> prior{};       // prior range: the cell centres
  std::array<double, 3> origin_shift{};  // added to the centres (depth2img origin)
  float voxel = 0.0025f;                // sparse voxel size (float32 of the official value)
  int32_t stride = 64;                  // sparse cells per grid cell
  uint32_t min_points = 100;            // range-filter fallback threshold
  uint32_t scene_points = 100000;       // multiview sample
  uint32_t classes = 81;
  std::array<float, 3> mean{123.675f, 116.28f, 103.53f}, std{58.395f, 57.12f, 57.375f};
};
Expected<OccupancyRules> read_occupancy_rules(const model::HyperTable& h);
// Cell centres, float32 (x, y, z, 0) per cell in [x][y][z] order (tools/reference/NOTES.md 9.2).
std::vector<float> occupancy_cell_centres(const OccupancyRules& r);

struct OccupancyPredictor::Impl {
  vk::Context* ctx = nullptr;
  vk::KernelCache* kernels = nullptr;
  OccupancyMode mode = OccupancyMode::kContinuous;
  OccupancyCapacities cap;
  OccupancyOptions opt;
  OccupancyRules rules;
  std::vector<std::string> names;

  // Networks.
  std::unique_ptr<nets::ResNet> resnet;
  std::unique_ptr<nets::FpnP2> fpn;
  std::unique_ptr<nets::MinkResNet> mink;
  std::unique_ptr<nets::ImVoxelNeck> neck;
  std::unique_ptr<nets::OccupancyHead> head;
  double macs[4] = {};
  uint64_t weight_bytes[4] = {};

  // Graph.
  std::unique_ptr<vk::Graph> graph;
  uint32_t seg_init = 0, seg_view = 0, seg_reset = 0, seg_answer = 0;
  ImageStaging image;                        // staging: the resized colour image
  DepthStaging depth;                        // staging: depth and its block; the device's points (read back)
  vk::TensorId points_in = vk::kNoTensor;    // staging: the points to insert (vec4)
  vk::TensorId frame_words = vk::kNoTensor;  // staging: the point count
  vk::TensorId view_params = vk::kNoTensor;  // staging: ops/view_fusion parameter block
  vk::TensorId labels_out = vk::kNoTensor;   // staging: uint32 labels per cell
  vk::TensorId counts = vk::kNoTensor;       // state: device counters
  vk::TensorId centres = vk::kNoTensor;      // weights: cell centres (vec4)
  vk::TensorId sums = vk::kNoTensor, views = vk::kNoTensor;  // state: the image volume's sums and counts
  vk::TensorId window_maps = vk::kNoTensor;  // state: P2 of each window view, one tensor
  ops::ViewFusionLevel fusion;
  VoxelSet voxels;                           // the 2.5 mm voxel set (persistent)
  uint32_t c_depth_chunks = 0, c_depth_valid = 0, c_cells = 0, c_zero = 0;
  // Dump copies (options.dump).
  struct Dumps {
    vk::TensorId p2 = vk::kNoTensor, image = vk::kNoTensor, points = vk::kNoTensor, input = vk::kNoTensor;
    vk::TensorId out0 = vk::kNoTensor, logits = vk::kNoTensor;
    std::array<vk::TensorId, 3> x{vk::kNoTensor, vk::kNoTensor, vk::kNoTensor};
    std::array<vk::TensorId, 3> up{vk::kNoTensor, vk::kNoTensor, vk::kNoTensor};
    std::array<vk::TensorId, 3> y{vk::kNoTensor, vk::kNoTensor, vk::kNoTensor};
    std::array<vk::TensorId, 4> sparse_coords{}, sparse_feats{};
  } dumps;

  // Host memory (one arena) and the answer.
  HostArena arena;
  uint64_t host_planned = 0;
  std::span<float> host_points;     // multiview: the pushed views' points (xyz)
  uint32_t host_point_count = 0;
  bool scene_points_given = false;  // multiview: host_points holds the scene's given points
  std::span<float> pending;         // continuous: the in-range points while the fallback lasts (xyz)
  uint32_t pending_count = 0;
  std::span<uint32_t> counts_host;
  std::span<uint32_t> labels_u32;
  std::span<uint8_t> labels;
  LatencyLog latency;
  OccupancyResult answer;
  OccupancyCounters counters;
  uint32_t last_points = 0;          // points inserted by the last answer

  FrameGate gate;
  ViewWindow window;
  uint64_t in_range_total = 0;       // continuous: in-range points of all frames so far
  bool set_has_fallback_points = false;  // the voxel set was built under the range fallback

  Status build(const nets::TensorSource& src, bool plan_only, vk::MemoryPlan* plan);
  // A frame's derived values, computed (and checked) before anything is written.
  struct PreparedFrame {
    Mat4f projection{};
    ops::DepthPointsParamBlock depth{};
  };
  Status prepare_frame(const FrameInput& f, PreparedFrame* p) const;
  Status stage_frame(const FrameInput& f, const PreparedFrame& p, ViewWindow::Step step);
  // Writes `n` xyz points (float stride 3, or 4 when `vec4`) to the staging input.
  uint32_t stage_points(const float* xyz, uint32_t n, bool vec4, bool in_range_only, uint32_t at);
  Status run_answer(int64_t frame, const FrameInput* f, uint32_t points, bool reset, bool fallback);
};

}  // namespace ep::perception
