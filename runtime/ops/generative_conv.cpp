#include "embodied/ops/generative_conv.h"

#include <algorithm>
#include <cstdio>
#include <cstring>

#include "embodied/ops/prefix_scan.h"

namespace ep::ops {
namespace {
constexpr uint32_t kLocal = 64;
uint32_t c4of(uint32_t c) { return (c + 3) / 4; }
struct Push {
  uint32_t c4in, c4out, in_count, in_capacity, out_count;
  int32_t child_stride;
  uint32_t finalize;
  uint32_t out_capacity, overflow;
};
}  // namespace

GenerativeConvTile generative_conv_tile(const GenerativeConvParams& p) {
  if (p.tile_rows && p.tile_ocv) return {p.tile_rows, p.tile_ocv};
  // As ops/sparse_conv (bench/bench_sparse_conv): 4 parents x 8 output vec4s where the output
  // fills them (each gathered input texel feeds 8 vec4s, each weight 4 rows), narrower otherwise.
  const uint32_t c4out = c4of(p.cout);
  if (c4out >= 8) return {4, 8};
  if (c4out >= 4) return {4, 4};
  if (c4out == 1) return {4, 1};
  return {2, 2};
}

namespace {
uint32_t blocks(const GenerativeConvParams& p) {
  const uint32_t ocv = generative_conv_tile(p).ocv;
  return (c4of(p.cout) + ocv - 1) / ocv;
}
}  // namespace

uint64_t generative_conv_packed_weight_floats(const GenerativeConvParams& p) {
  return uint64_t(blocks(p)) * 8 * c4of(p.cin) * generative_conv_tile(p).ocv * 16;
}
uint64_t generative_conv_packed_bias_floats(const GenerativeConvParams& p) {
  return uint64_t(blocks(p)) * generative_conv_tile(p).ocv * 4;
}

Status pack_generative_conv_weights(const GenerativeConvParams& p, const float* w, const float* bias,
                                    std::span<float> pw, std::span<float> pb) {
  if (pw.size() != generative_conv_packed_weight_floats(p) || pb.size() != generative_conv_packed_bias_floats(p)) {
    return Status(StatusCode::kInvalidArgument, "generative conv: packed weight buffers have the wrong size");
  }
  std::memset(pw.data(), 0, pw.size_bytes());
  std::memset(pb.data(), 0, pb.size_bytes());
  const uint32_t cin4 = c4of(p.cin), ocv = generative_conv_tile(p).ocv;
  for (uint32_t o = 0; o < p.cout; ++o) {
    const uint32_t oc4 = o / 4, lane = o % 4, block = oc4 / ocv, j = oc4 % ocv;
    pb[oc4 * 4 + lane] = bias ? bias[o] : 0.f;
    for (uint32_t k = 0; k < 8; ++k)
      for (uint32_t i = 0; i < p.cin; ++i) {
        const uint64_t vec = (((uint64_t(block) * 8 + k) * cin4 + i / 4) * ocv + j) * 4 + i % 4;
        pw[vec * 4 + lane] = w[(uint64_t(k) * p.cin + i) * p.cout + o];
      }
  }
  return Status::ok();
}

Status record_generative_conv(vk::GraphBuilder& g, const GenerativeConvParams& p, vk::View in, vk::View coords_in,
                              vk::View weights, vk::View bias, vk::View out, vk::View coords_out, vk::View counts) {
  if (!p.cin || !p.cout || !p.in_capacity || p.in_stride < 2 || p.in_stride % 2) {
    return Status(StatusCode::kInvalidArgument, "generative conv: channels, capacity and an even stride >= 2");
  }
  const uint32_t nb = blocks(p);
  const GenerativeConvTile t = generative_conv_tile(p);
  const vk::DeviceFeatures& f = g.context().features();
  const vk::DeviceLimits& lim = g.context().limits();
  const uint64_t wbytes = generative_conv_packed_weight_floats(p) * 4;
  const uint64_t in_bytes = uint64_t(p.in_capacity) * c4of(p.cin) * 16;
  const uint64_t texel_bytes = lim.max_texel_buffer_elements * 16;
  const uint64_t align = std::max<uint64_t>(lim.min_texel_offset_alignment, 16);
  const bool texel = p.texel && f.texel_rgba32f && in_bytes <= texel_bytes && wbytes <= texel_bytes &&
                     in.offset % align == 0 && weights.offset % align == 0;
  const bool shared = p.shared_weights && f.subgroup_shuffle && f.subgroup_size >= 4 && kLocal % f.subgroup_size == 0;
  if (wbytes > (texel ? texel_bytes : lim.max_storage_buffer_range)) {
    return Status(StatusCode::kUnsupported, "generative conv: weights exceed one binding");
  }
  if (uint64_t(nb) * 8 > 65535) return Status(StatusCode::kUnsupported, "generative conv: too many output blocks");
  if (p.out_rows() > 8ull * p.in_capacity) return Status(StatusCode::kInvalidArgument, "generative conv: output capacity above 8x input");
  Push push{c4of(p.cin), c4of(p.cout), p.in_count_index, p.in_capacity, p.out_count_index, p.in_stride / 2, 0,
            p.out_rows(), p.overflow_index};
  const uint64_t cb = uint64_t(std::max({p.in_count_index, p.out_count_index, p.overflow_index}) + 1) * 4;
  const vk::Arg a[] = {
      vk::in(in, in_bytes),
      vk::in(coords_in, uint64_t(p.in_capacity) * 16),
      vk::in(weights, wbytes),
      vk::in(bias, generative_conv_packed_bias_floats(p) * 4),
      vk::out(out, uint64_t(p.out_rows()) * c4of(p.cout) * 16),
      vk::out(coords_out, uint64_t(p.out_rows()) * 16),
      vk::inout(counts, cb),
  };
  vk::View args = g.tensor("generative conv args", 12, vk::MemoryCategory::kActivations);
  EP_RETURN_IF_ERROR(record_indirect_args(g, counts, p.in_count_index, kLocal * t.rows, p.in_capacity, args, nb * 8));
  char shader[48];
  std::snprintf(shader, sizeof(shader), "generative_conv_r%u_oc%u%s%s", t.rows, t.ocv, texel ? "_texel" : "",
                shared ? "" : "_plain");
  const vk::SpecConstants spec{static_cast<uint32_t>(p.act), shared ? f.subgroup_size : 1u};
  EP_RETURN_IF_ERROR(g.dispatch_indirect(shader, spec, a, &push, sizeof(push), args.tensor, args.offset));
  push.finalize = 1;
  return g.dispatch(shader, spec, a, &push, sizeof(push), {1, 1, 1});
}

void generative_conv_reference(const GenerativeConvParams& p, uint32_t rows, const float* in, const int32_t* cin4,
                               const float* w, const float* bias, float* out, int32_t* cout4) {
  const int32_t t = p.in_stride / 2;
  for (uint32_t r = 0; r < rows; ++r) {
    for (uint32_t k = 0; k < 8; ++k) {
      const uint32_t o = r * 8 + k;
      const int32_t off[3] = {int32_t(k & 1) * t, int32_t((k >> 1) & 1) * t, int32_t(k >> 2) * t};
      for (int a = 0; a < 3; ++a) cout4[o * 4 + a] = cin4[r * 4 + a] + off[a];
      cout4[o * 4 + 3] = 0;
      for (uint32_t c = 0; c < p.cout; ++c) {
        double acc = bias ? bias[c] : 0.0;
        for (uint32_t i = 0; i < p.cin; ++i) acc += double(in[size_t(r) * p.cin + i]) * w[(size_t(k) * p.cin + i) * p.cout + c];
        out[size_t(o) * p.cout + c] = activate(static_cast<float>(acc), p.act);
      }
    }
  }
}

}  // namespace ep::ops
