#include "embodied/ops/softmax.h"

#include <bit>
#include <cmath>
#include <limits>

#include "embodied/ops/dispatch_grid.h"

namespace ep::ops {

Status validate(const SoftmaxParams& p) {
  if (p.rows == 0 || p.length == 0) return Status::error(StatusCode::kInvalidArgument, "softmax: empty (%u rows of %u)", p.rows, p.length);
  if (p.stride_or_default() < p.length) return Status::error(StatusCode::kInvalidArgument, "softmax: stride %u below length %u", p.stride, p.length);
  if (p.mask && p.mask_rows == 0) return Status(StatusCode::kInvalidArgument, "softmax: mask_rows must be positive");
  if (!std::isfinite(p.scale)) return Status(StatusCode::kInvalidArgument, "softmax: scale must be finite");
  if (p.floats() > 0xffffffffull || uint64_t(p.mask_rows) * p.length > 0xffffffffull) {
    return Status(StatusCode::kOutOfRange, "softmax: tensor too large for 32-bit indexing");
  }
  return Status::ok();
}

Status record_softmax(vk::GraphBuilder& g, const SoftmaxParams& p, vk::View in, vk::View mask, vk::View out) {
  EP_RETURN_IF_ERROR(validate(p));
  const uint64_t bytes = p.floats() * 4;
  if (!p.mask) mask = in;
  const vk::Arg args[] = {vk::in(in, bytes), vk::in(mask, p.mask ? uint64_t(p.mask_rows) * p.length * 4 : 4), vk::out(out, bytes)};
  const uint32_t push[6] = {p.rows, p.length, p.stride_or_default(), std::bit_cast<uint32_t>(p.scale), p.mask ? p.mask_rows : 1u, 0};
  const vk::DeviceFeatures& f = g.context().features();
  const bool subgroup = p.variant == SoftmaxParams::Variant::kSubgroup ||
                        (p.variant == SoftmaxParams::Variant::kAuto && g.context().profile().subgroup_reductions);
  if (!subgroup) return g.dispatch("softmax", {p.mask ? 1u : 0u}, args, push, sizeof(push), grid_1d(p.rows, 64));
  if (!f.subgroup_arithmetic || f.subgroup_size == 0 || 64 % f.subgroup_size != 0) {
    return Status(StatusCode::kUnsupported, "softmax: the subgroup variant needs subgroup arithmetic in 64-lane workgroups");
  }
  return g.dispatch("softmax_subgroup", {p.mask ? 1u : 0u}, args, push, sizeof(push),
                    grid_1d(p.rows, 64 / f.subgroup_size));
}

void softmax_reference(const SoftmaxParams& p, const float* in, const float* mask, float* out) {
  const uint32_t stride = p.stride_or_default();
  for (uint32_t r = 0; r < p.rows; ++r) {
    const float* x = in + uint64_t(r) * stride;
    const float* mk = p.mask ? mask + uint64_t(r % p.mask_rows) * p.length : nullptr;
    float* y = out + uint64_t(r) * stride;
    auto v = [&](uint32_t j) { return x[j] * p.scale + (mk ? mk[j] : 0.f); };
    float m = -std::numeric_limits<float>::infinity();
    for (uint32_t j = 0; j < p.length; ++j) m = std::max(m, v(j));
    if (m == -std::numeric_limits<float>::infinity()) {
      for (uint32_t j = 0; j < p.length; ++j) y[j] = 0.f;
      continue;
    }
    double s = 0;
    for (uint32_t j = 0; j < p.length; ++j) s += std::exp(double(v(j)) - m);
    for (uint32_t j = 0; j < p.length; ++j) y[j] = static_cast<float>(std::exp(double(v(j)) - m) / s);
  }
}

}  // namespace ep::ops
