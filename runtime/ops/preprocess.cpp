#include "embodied/ops/preprocess.h"

#include <bit>
#include <cmath>

#include "embodied/ops/dispatch_grid.h"

namespace ep::ops {

Status validate(const PreprocessParams& p) {
  if (p.views == 0 || p.height == 0 || p.width == 0) {
    return Status::error(StatusCode::kInvalidArgument, "preprocess: empty image (%u views of %ux%u)", p.views, p.height, p.width);
  }
  if (p.pixels() > 0xffffffffull / 3) return Status(StatusCode::kOutOfRange, "preprocess: too many pixels for 32-bit indexing");
  for (int c = 0; c < 3; ++c) {
    if (!std::isfinite(p.mean[c]) || !std::isfinite(p.std[c]) || p.std[c] == 0.f) {
      return Status::error(StatusCode::kInvalidArgument, "preprocess: channel %d needs a finite mean and a finite non-zero std", c);
    }
  }
  return Status::ok();
}

Status record_preprocess(vk::GraphBuilder& g, const PreprocessParams& p, vk::View bgr, vk::View out) {
  EP_RETURN_IF_ERROR(validate(p));
  const uint32_t pixels = static_cast<uint32_t>(p.pixels());
  const uint32_t push[8] = {pixels,
                            static_cast<uint32_t>(p.bgr_bytes() / 4),
                            std::bit_cast<uint32_t>(p.mean[0]),
                            std::bit_cast<uint32_t>(p.mean[1]),
                            std::bit_cast<uint32_t>(p.mean[2]),
                            std::bit_cast<uint32_t>(p.std[0]),
                            std::bit_cast<uint32_t>(p.std[1]),
                            std::bit_cast<uint32_t>(p.std[2])};
  const vk::Arg args[] = {vk::in(bgr, p.bgr_bytes()), vk::out(out, p.out_floats() * 4)};
  // Four pixels (three words) per invocation.
  return g.dispatch("preprocess", {}, args, push, sizeof(push), grid_1d((uint64_t(pixels) + 3) / 4, 64));
}

void preprocess_reference(const PreprocessParams& p, const uint8_t* bgr, float* out) {
  for (uint64_t i = 0; i < p.pixels(); ++i) {
    const uint8_t* px = bgr + i * 3;
    for (int c = 0; c < 3; ++c) out[i * 4 + c] = (float(px[2 - c]) - p.mean[c]) / p.std[c];
    out[i * 4 + 3] = 0.f;
  }
}

}  // namespace ep::ops
