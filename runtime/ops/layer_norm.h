// LayerNorm over the last axis of a [rows][channels] float tensor, as torch.nn.LayerNorm:
//   out = (x - mean) / sqrt(var + eps) * weight + bias,  var the biased variance of the row.
// channels is a multiple of 4 (vec4 access); weight and bias are [channels].
#pragma once

#include <cstdint>

#include "embodied/core/status.h"
#include "embodied/vk/graph.h"

namespace ep::ops {

struct LayerNormParams {
  uint32_t rows = 0;
  uint32_t channels = 0;
  uint32_t stride = 0;  // floats between rows of in and out (multiple of 4); 0 = channels
  float eps = 1e-5f;
  uint32_t stride_or_default() const { return stride ? stride : channels; }
  uint64_t floats() const { return uint64_t(rows - 1) * stride_or_default() + channels; }
};

Status validate(const LayerNormParams& p);

// `params` holds weight[channels] then bias[channels]. `out` may be `in` itself.
Status record_layer_norm(vk::GraphBuilder& g, const LayerNormParams& p, vk::View in, vk::View params, vk::View out);

void layer_norm_reference(const LayerNormParams& p, const float* in, const float* weight, const float* bias, float* out);

}  // namespace ep::ops
