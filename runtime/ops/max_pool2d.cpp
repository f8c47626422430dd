#include "embodied/ops/max_pool2d.h"

#include <algorithm>
#include <limits>

#include "embodied/ops/dispatch_grid.h"

namespace ep::ops {

Status validate(const MaxPool2dParams& p) {
  if (p.batch == 0 || p.channels == 0 || p.channels % 4) {
    return Status::error(StatusCode::kInvalidArgument, "max_pool2d: batch %u and channels %u must be positive, channels a multiple of 4",
                         p.batch, p.channels);
  }
  if (p.kernel_h == 0 || p.kernel_w == 0 || p.stride_h == 0 || p.stride_w == 0) {
    return Status(StatusCode::kInvalidArgument, "max_pool2d: kernel and stride must be positive");
  }
  // torch's rule; it also guarantees that every window holds at least one in-image element.
  if (2 * p.pad_h > p.kernel_h || 2 * p.pad_w > p.kernel_w) {
    return Status::error(StatusCode::kInvalidArgument, "max_pool2d: pad (%u, %u) exceeds half the kernel (%u, %u)", p.pad_h,
                         p.pad_w, p.kernel_h, p.kernel_w);
  }
  if (p.in_h + 2 * p.pad_h < p.kernel_h || p.in_w + 2 * p.pad_w < p.kernel_w) {
    return Status::error(StatusCode::kInvalidArgument, "max_pool2d: input %ux%u smaller than the kernel %ux%u", p.in_h, p.in_w,
                         p.kernel_h, p.kernel_w);
  }
  if (p.out_floats() / 4 > 0xffffffffull || p.in_floats() / 4 > 0xffffffffull) {
    return Status(StatusCode::kOutOfRange, "max_pool2d: tensor too large for 32-bit indexing");
  }
  return Status::ok();
}

Status record_max_pool2d(vk::GraphBuilder& g, const MaxPool2dParams& p, vk::View in, vk::View out) {
  EP_RETURN_IF_ERROR(validate(p));
  const uint32_t push[11] = {p.batch * (p.channels / 4), p.in_h, p.in_w, p.out_h(), p.out_w(), p.kernel_h,
                             p.kernel_w, p.stride_h, p.stride_w, p.pad_h, p.pad_w};
  const vk::Arg args[] = {vk::in(in, p.in_floats() * 4), vk::out(out, p.out_floats() * 4)};
  return g.dispatch("max_pool2d", {}, args, push, sizeof(push), grid_1d(p.out_floats() / 4, 64));
}

void max_pool2d_reference(const MaxPool2dParams& p, const float* in, float* out) {
  const uint32_t planes = p.batch * p.channels / 4, oh = p.out_h(), ow = p.out_w();
  for (uint32_t pl = 0; pl < planes; ++pl) {
    const float* src = in + uint64_t(pl) * p.in_h * p.in_w * 4;
    float* dst = out + uint64_t(pl) * oh * ow * 4;
    for (uint32_t oy = 0; oy < oh; ++oy) {
      for (uint32_t ox = 0; ox < ow; ++ox) {
        for (uint32_t c = 0; c < 4; ++c) {
          float m = -std::numeric_limits<float>::infinity();
          for (uint32_t ky = 0; ky < p.kernel_h; ++ky) {
            const int64_t y = int64_t(oy) * p.stride_h - p.pad_h + ky;
            if (y < 0 || y >= p.in_h) continue;
            for (uint32_t kx = 0; kx < p.kernel_w; ++kx) {
              const int64_t x = int64_t(ox) * p.stride_w - p.pad_w + kx;
              if (x < 0 || x >= p.in_w) continue;
              m = std::max(m, src[(y * p.in_w + x) * 4 + c]);
            }
          }
          dst[(uint64_t(oy) * ow + ox) * 4 + c] = m;
        }
      }
    }
  }
}

}  // namespace ep::ops
