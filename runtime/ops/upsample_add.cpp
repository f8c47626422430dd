#include "embodied/ops/upsample_add.h"

#include <bit>
#include <cmath>

#include "embodied/ops/dispatch_grid.h"

namespace ep::ops {
namespace {

float nearest_scale(uint32_t in_size, uint32_t out_size) { return float(in_size) / float(out_size); }

}  // namespace

Status validate(const UpsampleAddParams& p) {
  if (p.batch == 0 || p.channels == 0 || p.channels % 4) {
    return Status::error(StatusCode::kInvalidArgument, "upsample_add: batch %u and channels %u must be positive, channels a multiple of 4",
                         p.batch, p.channels);
  }
  if (p.in_h == 0 || p.in_w == 0 || p.out_h == 0 || p.out_w == 0) {
    return Status::error(StatusCode::kInvalidArgument, "upsample_add: empty size (coarse %ux%u, out %ux%u)", p.in_h, p.in_w, p.out_h,
                         p.out_w);
  }
  // Beyond 2^24 fp32 no longer holds every index exactly.
  if (p.out_h > (1u << 24) || p.out_w > (1u << 24) || p.out_floats() / 4 > 0xffffffffull) {
    return Status(StatusCode::kOutOfRange, "upsample_add: tensor too large");
  }
  return Status::ok();
}

uint32_t nearest_source_index(uint32_t dst, uint32_t in_size, uint32_t out_size) {
  const float src = std::floor(float(dst) * nearest_scale(in_size, out_size));
  const uint32_t s = static_cast<uint32_t>(src);
  return s < in_size ? s : in_size - 1;
}

Status record_upsample_add(vk::GraphBuilder& g, const UpsampleAddParams& p, vk::View coarse, vk::View lateral, vk::View out) {
  EP_RETURN_IF_ERROR(validate(p));
  const uint32_t push[8] = {p.batch * (p.channels / 4), p.in_h, p.in_w, p.out_h, p.out_w,
                            std::bit_cast<uint32_t>(nearest_scale(p.in_h, p.out_h)),
                            std::bit_cast<uint32_t>(nearest_scale(p.in_w, p.out_w)), 0};
  const uint64_t out_bytes = p.out_floats() * 4;
  const vk::Arg args[] = {vk::in(coarse, p.coarse_floats() * 4), vk::in(lateral, out_bytes), vk::out(out, out_bytes)};
  return g.dispatch("upsample_add", {}, args, push, sizeof(push), grid_1d(p.out_floats() / 4, 64));
}

void upsample_add_reference(const UpsampleAddParams& p, const float* coarse, const float* lateral, float* out) {
  const uint32_t planes = p.batch * p.channels / 4;
  for (uint32_t pl = 0; pl < planes; ++pl) {
    for (uint32_t y = 0; y < p.out_h; ++y) {
      const uint32_t sy = nearest_source_index(y, p.in_h, p.out_h);
      for (uint32_t x = 0; x < p.out_w; ++x) {
        const uint32_t sx = nearest_source_index(x, p.in_w, p.out_w);
        const uint64_t o = ((uint64_t(pl) * p.out_h + y) * p.out_w + x) * 4;
        const uint64_t s = ((uint64_t(pl) * p.in_h + sy) * p.in_w + sx) * 4;
        for (int c = 0; c < 4; ++c) out[o + c] = lateral[o + c] + coarse[s + c];
      }
    }
  }
}

}  // namespace ep::ops
