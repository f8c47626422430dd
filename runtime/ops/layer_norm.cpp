#include "embodied/ops/layer_norm.h"

#include <bit>
#include <cmath>

#include "embodied/ops/dispatch_grid.h"

namespace ep::ops {

Status validate(const LayerNormParams& p) {
  if (p.rows == 0 || p.channels == 0 || p.channels % 4) {
    return Status::error(StatusCode::kInvalidArgument, "layer_norm: %u rows of %u channels (a positive multiple of 4 needed)", p.rows,
                         p.channels);
  }
  if (p.stride_or_default() < p.channels || p.stride_or_default() % 4) {
    return Status::error(StatusCode::kInvalidArgument, "layer_norm: stride %u must be a multiple of 4 covering a row", p.stride);
  }
  if (!(p.eps > 0.f) || !std::isfinite(p.eps)) return Status(StatusCode::kInvalidArgument, "layer_norm: eps must be positive");
  if (p.floats() > 0xffffffffull) return Status(StatusCode::kOutOfRange, "layer_norm: tensor too large for 32-bit indexing");
  return Status::ok();
}

Status record_layer_norm(vk::GraphBuilder& g, const LayerNormParams& p, vk::View in, vk::View params, vk::View out) {
  EP_RETURN_IF_ERROR(validate(p));
  const uint64_t bytes = p.floats() * 4;
  const vk::Arg args[] = {vk::in(in, bytes), vk::in(params, uint64_t(p.channels) * 8), vk::out(out, bytes)};
  const uint32_t push[4] = {p.rows, p.channels / 4, p.stride_or_default() / 4, std::bit_cast<uint32_t>(p.eps)};
  return g.dispatch("layer_norm", {}, args, push, sizeof(push), grid_1d(p.rows, 64));
}

void layer_norm_reference(const LayerNormParams& p, const float* in, const float* weight, const float* bias, float* out) {
  const uint32_t stride = p.stride_or_default();
  for (uint32_t r = 0; r < p.rows; ++r) {
    const float* x = in + uint64_t(r) * stride;
    float* y = out + uint64_t(r) * stride;
    double mean = 0, var = 0;
    for (uint32_t c = 0; c < p.channels; ++c) mean += x[c];
    mean /= p.channels;
    for (uint32_t c = 0; c < p.channels; ++c) var += (x[c] - mean) * (x[c] - mean);
    var /= p.channels;
    const double inv = 1.0 / std::sqrt(var + p.eps);
    for (uint32_t c = 0; c < p.channels; ++c) y[c] = static_cast<float>((x[c] - mean) * inv * weight[c] + bias[c]);
  }
}

}  // namespace ep::ops
