// FPN top-down step on C4 tensors ([N][C/4][H][W][4] floats):
//   out = lateral + nearest_resize(coarse, to lateral's H x W)
// with torch F.interpolate(mode='nearest', size=...) indexing: src = min(floor(dst * s), in - 1)
// where s = float(in) / float(out) is rounded to fp32 first, as torch does; the exact rational
// floor(dst * in / out) differs from torch for some sizes (e.g. 62 -> 14).
#pragma once

#include <cstdint>

#include "embodied/core/status.h"
#include "embodied/vk/graph.h"

namespace ep::ops {

struct UpsampleAddParams {
  uint32_t batch = 1;
  uint32_t channels = 0;          // a multiple of 4
  uint32_t in_h = 0, in_w = 0;    // coarse
  uint32_t out_h = 0, out_w = 0;  // lateral and out
  uint64_t coarse_floats() const { return uint64_t(batch) * channels * in_h * in_w; }
  uint64_t out_floats() const { return uint64_t(batch) * channels * out_h * out_w; }
};

Status validate(const UpsampleAddParams& p);

// Source row (or column) of output row `dst`, as torch computes it.
uint32_t nearest_source_index(uint32_t dst, uint32_t in_size, uint32_t out_size);

// `out` may be `lateral` itself (in-place FPN update).
Status record_upsample_add(vk::GraphBuilder& g, const UpsampleAddParams& p, vk::View coarse, vk::View lateral, vk::View out);

void upsample_add_reference(const UpsampleAddParams& p, const float* coarse, const float* lateral, float* out);

}  // namespace ep::ops
