// Masked row maximum of a [rows][length] float matrix (row stride `stride`):
//   out[r] = max_j (x[r][j] * scale + col_mask[j]) + bias + row_mask[r]
// The grounding head's contrastive score of a row is this over the text positions of its
// logits q.t (scale 1 / sqrt(D), the learned bias, col_mask -inf on padded text positions,
// row_mask -inf on invalid rows). max(v + b) = max(v) + b exactly, so adding the bias after
// the maximum is the official per-element sum. A row whose every term is -inf gives -inf.
#pragma once

#include <cstdint>

#include "embodied/core/status.h"
#include "embodied/vk/graph.h"

namespace ep::ops {

struct RowMaxParams {
  uint32_t rows = 0, length = 0;
  uint32_t stride = 0;  // floats between rows; 0 = length
  float scale = 1.f, bias = 0.f;
  bool col_mask = false, row_mask = false;
  uint32_t stride_or_default() const { return stride ? stride : length; }
};

Status validate(const RowMaxParams& p);

// Masks are ignored (may be invalid Views) unless enabled.
Status record_row_max(vk::GraphBuilder& g, const RowMaxParams& p, vk::View in, vk::View col_mask, vk::View row_mask,
                      vk::View out);

void row_max_reference(const RowMaxParams& p, const float* in, const float* col_mask, const float* row_mask, float* out);

}  // namespace ep::ops
