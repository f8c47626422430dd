// A view's colour image on its way to the image encoder: the official cv2 INTER_LINEAR resize to
// size x size on the host, straight into a staging buffer (planned at start-up), and on the
// device the normalisation into the encoder's C4 input (ops/preprocess.h).
#pragma once

#include <array>
#include <cstdint>

#include "embodied/core/status.h"
#include "embodied/perception/frame_input.h"
#include "embodied/vk/graph.h"

namespace ep::perception {

class ImageStaging {
 public:
  void plan(vk::GraphBuilder& g, uint32_t size);
  // Records the normalisation of the staged image into a new activation, which it returns.
  Expected<vk::View> record(vk::GraphBuilder& g, const std::array<float, 3>& mean, const std::array<float, 3>& std) const;
  // Resizes the frame's colour image into the staging buffer.
  Status write(vk::Graph& graph, const FrameInput& f) const;

  uint32_t size() const { return size_; }
  // The resize's scale factors for a frame (the window's projection follows them).
  float scale_x(const FrameInput& f) const { return float(size_) / float(f.width); }
  float scale_y(const FrameInput& f) const { return float(size_) / float(f.height); }

 private:
  uint32_t size_ = 0;
  vk::TensorId words_ = vk::kNoTensor;
};

}  // namespace ep::perception
