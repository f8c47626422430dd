// Internal state of perception::Detector (runtime/perception/detector*.cpp only).
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "embodied/core/host_arena.h"
#include "embodied/nets/fcaf3d_head.h"
#include "embodied/perception/detector.h"
#include "embodied/perception/rotated_nms.h"
#include "embodied/perception/scene_encoder.h"

namespace ep::perception {

struct LevelReadback {  // host copies of one head level's nms_pre rows
  std::span<int32_t> coords;
  std::span<float> pred;
  std::span<uint32_t> source;
  std::span<uint32_t> order;
  std::span<float> key;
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
  SceneOptions scene_options;

  // Networks and the graph.
  SceneEncoder scene;
  std::unique_ptr<nets::Fcaf3dHead> head;
  std::unique_ptr<vk::Graph> graph;

  // Host memory (one arena) and the answer.
  HostArena arena;
  std::array<LevelReadback, 4> readback;
  std::span<float> cand_boxes, cand_scores;
  std::span<uint32_t> cand_level, cand_row;
  uint32_t candidates = 0;
  std::span<float> out_boxes, out_scores;
  std::span<uint32_t> out_labels, out_candidates;
  std::span<DetectionBox> boxes;
  std::span<std::byte> nms_memory;
  NmsCapacity nms_capacity;
  DetectionResult answer;

  Status build(const model::ModelFile& model);
  Status post_process();
};

}  // namespace ep::perception
