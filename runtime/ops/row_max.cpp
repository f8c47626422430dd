#include "embodied/ops/row_max.h"

#include <bit>
#include <cmath>
#include <limits>

#include "embodied/ops/dispatch_grid.h"

namespace ep::ops {

Status validate(const RowMaxParams& p) {
  if (!p.rows || !p.length || p.stride_or_default() < p.length) {
    return Status::error(StatusCode::kInvalidArgument, "row_max: %u rows of %u (stride %u)", p.rows, p.length, p.stride);
  }
  if (!std::isfinite(p.scale) || !std::isfinite(p.bias)) return Status(StatusCode::kInvalidArgument, "row_max: scale and bias must be finite");
  if (uint64_t(p.rows) * p.stride_or_default() > 0xffffffffull) return Status(StatusCode::kOutOfRange, "row_max: too large");
  return Status::ok();
}

Status record_row_max(vk::GraphBuilder& g, const RowMaxParams& p, vk::View in, vk::View col_mask, vk::View row_mask,
                      vk::View out) {
  EP_RETURN_IF_ERROR(validate(p));
  const uint64_t bytes = (uint64_t(p.rows - 1) * p.stride_or_default() + p.length) * 4;
  if (!p.col_mask) col_mask = in;
  if (!p.row_mask) row_mask = in;
  const vk::Arg args[] = {vk::in(in, bytes), vk::in(col_mask, p.col_mask ? uint64_t(p.length) * 4 : 4),
                          vk::in(row_mask, p.row_mask ? uint64_t(p.rows) * 4 : 4), vk::out(out, uint64_t(p.rows) * 4)};
  const uint32_t push[5] = {p.rows, p.length, p.stride_or_default(), std::bit_cast<uint32_t>(p.scale),
                            std::bit_cast<uint32_t>(p.bias)};
  return g.dispatch("row_max", {p.col_mask ? 1u : 0u, p.row_mask ? 1u : 0u}, args, push, sizeof(push), grid_1d(p.rows, 64));
}

void row_max_reference(const RowMaxParams& p, const float* in, const float* col_mask, const float* row_mask, float* out) {
  const float ninf = -std::numeric_limits<float>::infinity();
  for (uint32_t r = 0; r < p.rows; ++r) {
    float m = ninf;
    for (uint32_t j = 0; j < p.length; ++j) {
      float v = in[uint64_t(r) * p.stride_or_default() + j] * p.scale;
      if (p.col_mask) v += col_mask[j];
      m = std::max(m, v);
    }
    if (m != ninf) m += p.bias;
    if (p.row_mask) m += row_mask[r];
    out[r] = m;
  }
}

}  // namespace ep::ops
