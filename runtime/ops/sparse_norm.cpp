#include "embodied/ops/sparse_norm.h"

#include <array>
#include <cmath>
#include <cstring>

#include "embodied/ops/dispatch_grid.h"
#include "embodied/ops/prefix_scan.h"

namespace ep::ops {
namespace {
constexpr uint32_t kChunk = 256;
struct Push {
  uint32_t c4, count_index, capacity, chunks;
  float eps;
};
uint32_t c4of(uint32_t c) { return (c + 3) / 4; }
uint32_t chunks(const InstanceNormParams& p) { return (p.capacity + kChunk - 1) / kChunk; }
}  // namespace

uint64_t instance_norm_scratch_bytes(const InstanceNormParams& p) {
  return (uint64_t(chunks(p)) + 2) * c4of(p.channels) * 16;
}
uint64_t instance_norm_affine_floats(const InstanceNormParams& p) { return uint64_t(c4of(p.channels)) * 8; }

Status pack_instance_norm_affine(const InstanceNormParams& p, const float* w, const float* b, std::span<float> out) {
  if (out.size() != instance_norm_affine_floats(p)) return Status(StatusCode::kInvalidArgument, "instance norm: affine size");
  std::memset(out.data(), 0, out.size_bytes());
  const uint32_t padded = c4of(p.channels) * 4;
  for (uint32_t c = 0; c < p.channels; ++c) {
    out[c] = w[c];
    out[padded + c] = b[c];
  }
  return Status::ok();
}

Status record_instance_norm(vk::GraphBuilder& g, const InstanceNormParams& p, vk::View input, vk::View affine,
                            vk::View scratch, vk::View output, vk::View counts) {
  if (!p.channels || !p.capacity) return Status(StatusCode::kInvalidArgument, "instance norm: empty shape");
  const uint32_t c4 = c4of(p.channels), nch = chunks(p);
  const Push push{c4, p.count_index, p.capacity, nch, p.eps};
  const uint64_t rows_bytes = uint64_t(p.capacity) * c4 * 16;
  const vk::View partials = scratch;
  const vk::View stats = scratch.at(uint64_t(nch) * c4 * 16);
  const uint64_t cb = uint64_t(p.count_index + 1) * 4;
  auto args_for = [&](uint32_t mode) {
    return std::array<vk::Arg, 6>{vk::in(input, rows_bytes),
                                  mode == 0 || mode == 2 ? vk::out(partials, uint64_t(nch) * c4 * 16)
                                                         : vk::in(partials, uint64_t(nch) * c4 * 16),
                                  mode == 4 || mode == 2 ? vk::in(stats, uint64_t(c4) * 32) : vk::inout(stats, uint64_t(c4) * 32),
                                  vk::in(affine, uint64_t(c4) * 32),
                                  vk::out(output, rows_bytes),
                                  vk::in(counts, cb)};
  };
  const uint32_t act = static_cast<uint32_t>(p.act);
  for (uint32_t mode = 0; mode < 4; ++mode) {
    const auto a = args_for(mode);
    const uint64_t items = (mode == 0 || mode == 2) ? uint64_t(nch) * c4 : c4;
    EP_RETURN_IF_ERROR(g.dispatch("sparse_instance_norm", {mode, act}, a, &push, sizeof(push), grid_1d(items, 64)));
  }
  vk::View args = g.tensor("instance norm args", 12, vk::MemoryCategory::kActivations);
  EP_RETURN_IF_ERROR(record_indirect_args(g, counts, p.count_index, 64, p.capacity, args));
  const auto a = args_for(4);
  return g.dispatch_indirect("sparse_instance_norm", {4, act}, a, &push, sizeof(push), args.tensor, args.offset);
}

void instance_norm_reference(const InstanceNormParams& p, uint32_t rows, const float* in, const float* w,
                             const float* b, float* out) {
  for (uint32_t c = 0; c < p.channels; ++c) {
    double mean = 0, var = 0;
    for (uint32_t r = 0; r < rows; ++r) mean += in[size_t(r) * p.channels + c];
    mean = rows ? mean / rows : 0.0;
    for (uint32_t r = 0; r < rows; ++r) {
      const double d = in[size_t(r) * p.channels + c] - mean;
      var += d * d;
    }
    var = rows ? var / rows : 0.0;
    for (uint32_t r = 0; r < rows; ++r) {
      const double v = (in[size_t(r) * p.channels + c] - mean) / std::sqrt(var + p.eps) * w[c] + b[c];
      out[size_t(r) * p.channels + c] = activate(static_cast<float>(v), p.act);
    }
  }
}

}  // namespace ep::ops
