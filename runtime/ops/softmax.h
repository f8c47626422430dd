// Softmax over the last axis of a [rows][length] float tensor, numerically stable:
//   out[r][j] = exp(v[j] - max v) / sum exp(v - max v),  v[j] = in[r][j] * scale + mask[r % mask_rows][j]
// The mask is optional and additive (-inf masks a position out); mask_rows = 1 broadcasts one
// mask row over all rows (attention key padding), mask_rows = queries repeats it per head. A row
// whose every v is -inf has no defined softmax; it becomes all zeros (no NaN).
#pragma once

#include <cstdint>

#include "embodied/core/status.h"
#include "embodied/vk/graph.h"

namespace ep::ops {

struct SoftmaxParams {
  uint32_t rows = 0;
  uint32_t length = 0;     // softmax axis
  uint32_t stride = 0;     // floats between rows of in and out; 0 = length
  float scale = 1.f;       // applied to in before the mask (attention's 1 / sqrt(d))
  bool mask = false;
  uint32_t mask_rows = 1;  // rows of the mask, which is packed [mask_rows][length]
  // Per-row invocation (the `cpu` profile) or one subgroup per row with subgroup reductions
  // (profile().subgroup_reductions); kAuto follows the profile.
  enum class Variant : uint32_t { kAuto = 0, kRow, kSubgroup } variant = Variant::kAuto;
  uint32_t stride_or_default() const { return stride ? stride : length; }
  uint64_t floats() const { return uint64_t(rows - 1) * stride_or_default() + length; }
};

Status validate(const SoftmaxParams& p);

// `mask` is ignored unless p.mask; `out` may be `in` itself.
Status record_softmax(vk::GraphBuilder& g, const SoftmaxParams& p, vk::View in, vk::View mask, vk::View out);

void softmax_reference(const SoftmaxParams& p, const float* in, const float* mask, float* out);

}  // namespace ep::ops
