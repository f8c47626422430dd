// Host-side resize of 8-bit BGR images with OpenCV's cv::resize INTER_LINEAR, the call the
// official pipeline makes (mmcv Resize, cv2 backend), so the result is bit-exact with it. The
// 480x480 network input is made here and then normalised on the device (ops/preprocess.h).
//
// The destination is the caller's preallocated buffer: the project allocates nothing per frame.
// OpenCV may allocate internally (coefficient tables, its thread pool); that happens inside an
// alloc::Scope::kCodec guard, so the accounting reports it as codec work, not as the project's.
#pragma once

#include <cstddef>
#include <cstdint>

#include "embodied/core/status.h"

namespace ep::ops {

struct ConstImageBgr8 {
  const uint8_t* data = nullptr;
  uint32_t width = 0, height = 0;
  size_t stride = 0;  // bytes per row, at least width * 3
};

struct ImageBgr8 {
  uint8_t* data = nullptr;
  uint32_t width = 0, height = 0;
  size_t stride = 0;
};

// dst = cv::resize(src, (dst.width, dst.height), INTER_LINEAR). The two must not overlap.
Status resize_bgr8(const ConstImageBgr8& src, const ImageBgr8& dst);

}  // namespace ep::ops
