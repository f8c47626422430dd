// One depth image as the odometry reads it: 16-bit raw values (0 = no measurement), their
// scale and the pinhole intrinsics of the depth camera. The pixels belong to the caller.
#pragma once

#include <cstdint>

#include "embodied/core/status.h"

namespace ep::odometry {

struct DepthView {
  const uint16_t* depth = nullptr;  // row-major, width values per row
  uint32_t width = 0, height = 0;
  double depth_shift = 1000;        // raw units per metre
  double fx = 0, fy = 0, cx = 0, cy = 0;
};

// kInvalidArgument unless the pixels exist, the size is within max_width x max_height, and the
// scale and intrinsics are finite with depth_shift, fx, fy > 0.
Status check_depth_view(const DepthView& d, uint32_t max_width, uint32_t max_height);

}  // namespace ep::odometry
