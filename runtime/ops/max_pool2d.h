// 2-D max pooling on C4 tensors ([N][C/4][H][W][4] floats), as torch.nn.MaxPool2d with
// ceil_mode=False and dilation 1: padding acts as -inf, so every output is the max of the window's
// in-image elements. The ResNet stem uses kernel 3, stride 2, pad 1 (240x240 -> 120x120).
#pragma once

#include <cstdint>

#include "embodied/core/status.h"
#include "embodied/vk/graph.h"

namespace ep::ops {

struct MaxPool2dParams {
  uint32_t batch = 1;
  uint32_t channels = 0;  // a multiple of 4
  uint32_t in_h = 0, in_w = 0;
  uint32_t kernel_h = 3, kernel_w = 3;
  uint32_t stride_h = 2, stride_w = 2;
  uint32_t pad_h = 1, pad_w = 1;  // at most half the kernel, as torch requires

  // floor((in + 2 pad - kernel) / stride) + 1
  uint32_t out_h() const { return (in_h + 2 * pad_h - kernel_h) / stride_h + 1; }
  uint32_t out_w() const { return (in_w + 2 * pad_w - kernel_w) / stride_w + 1; }
  uint64_t in_floats() const { return uint64_t(batch) * channels * in_h * in_w; }
  uint64_t out_floats() const { return uint64_t(batch) * channels * out_h() * out_w(); }
};

Status validate(const MaxPool2dParams& p);

// out = max_pool(in); both C4. NaN inputs are not propagated reliably (GLSL max()).
Status record_max_pool2d(vk::GraphBuilder& g, const MaxPool2dParams& p, vk::View in, vk::View out);

void max_pool2d_reference(const MaxPool2dParams& p, const float* in, float* out);

}  // namespace ep::ops
