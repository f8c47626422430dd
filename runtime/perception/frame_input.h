// One RGB-D frame as every pipeline takes it (detector, grounder, occupancy predictor): the
// colour image, depth or explicit points, the cameras' intrinsics, the pose and the frame's
// place in its source. The pipelines check it (perception/frame_checks.h) before using it.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace ep::perception {

// Matrices are 4x4 row-major (a 3x3 intrinsic padded with identity).
struct FrameInput {
  const uint8_t* bgr = nullptr;  // 8-bit BGR, `width` x `height`, `stride` bytes per row
  uint32_t width = 0, height = 0;
  size_t stride = 0;
  const uint16_t* depth = nullptr;  // depth units, 0 = none; may be null with explicit points
  uint32_t depth_width = 0, depth_height = 0;
  double depth_shift = 1000;        // units per metre
  uint32_t invalid_depth = 0;       // a raw value meaning "no measurement" (7-Scenes: 65535)
  const float* points = nullptr;    // explicit points, xyz rows in the axis-aligned frame
  uint32_t point_count = 0;
  std::array<double, 16> cam2img{};        // colour intrinsics at the colour image's size
  std::array<double, 16> depth_cam2img{};  // depth intrinsics
  std::array<double, 16> cam2global{};     // camera -> world (OpenCV camera axes)
  // False when the frame's pose was missing or failed validation upstream (a pose source):
  // the frame is refused rather than placed at a made-up pose.
  bool pose_valid = true;
  std::array<double, 16> axis_align{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  double timestamp = 0;
  bool has_timestamp = false;
  int64_t index = 0;  // the frame's position in its source
};

}  // namespace ep::perception
