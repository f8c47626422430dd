// A view's depth on its way to the device: the staging buffers for the raw depth image and its
// parameter block (planned at start-up), the recorded depth -> points op (ops/depth_points.h)
// with its scratch, and per frame the block derived from the frame (encode: checks only, writes
// nothing) and the upload (write). With explicit points there is nothing to stage.
#pragma once

#include <cstdint>

#include "embodied/core/status.h"
#include "embodied/ops/depth_points.h"
#include "embodied/perception/frame_input.h"
#include "embodied/vk/graph.h"

namespace ep::perception {

class DepthStaging {
 public:
  // Plans the staging tensors for depth images up to `max_width` x `max_height` and a budget of
  // `points_per_frame` points; `read_back` adds a host-visible buffer for the points the device
  // makes (record them into points_read_back()).
  void plan(vk::GraphBuilder& g, uint32_t max_width, uint32_t max_height, uint32_t points_per_frame, bool read_back);
  // Records depth -> points into `points` (point_capacity vec4 rows), the counters in `counts`.
  Status record(vk::GraphBuilder& g, vk::View points, vk::View counts, const ops::DepthPointsCounters& c) const;

  // The frame's parameter block: its depth intrinsics, A * T and the point budget.
  Status encode(const FrameInput& f, ops::DepthPointsParamBlock* block) const;
  // Uploads the block and the depth image.
  Status write(vk::Graph& graph, const FrameInput& f, const ops::DepthPointsParamBlock& block) const;

  const ops::DepthPointsConfig& config() const { return cfg_; }
  vk::TensorId points_read_back() const { return points_out_; }

 private:
  ops::DepthPointsConfig cfg_;
  vk::TensorId words_ = vk::kNoTensor, params_ = vk::kNoTensor, points_out_ = vk::kNoTensor;
};

}  // namespace ep::perception
