#include "embodied/ops/conv3d_gemm.h"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <iterator>
#include <string>
#include <vector>

#include "embodied/ops/conv2d.h"

namespace ep::ops {
namespace {

constexpr uint32_t kLocalSize = 64;

struct GatherPush {
  uint32_t xi, yi, zi, xo, yo, zo, kernel, stride, pad, tpad, c4in, k_first, k_count;
};
// The transposed form's GEMM (SCATTER_OUT): the input volume's Y and Z locate the output cells.
struct ScatterPush {
  Winograd3dGemmPush gemm;
  uint32_t yi, zi;
};

// The GEMM tiles built with the fused output (shaders/conv3d_gemm.shaders.cmake).
constexpr Winograd3dTile kBuilt[] = {{2, 4}, {1, 8}, {2, 2}, {2, 8}};

uint64_t packed_index(const Winograd3dPlan& p, uint32_t oc, uint32_t ic, uint32_t tap) {
  const uint32_t mo = p.tile.mo, oc4 = oc / 4, block = oc4 / mo, j = oc4 % mo;
  // The strided form: k = tap x input vec4 of its one point; the transposed: point = tap, k = ic / 4.
  const uint32_t k = tap * c4(p.shape.cin) + ic / 4;
  return ((((uint64_t(block) * p.points * p.k4 + k) * 4 + ic % 4) * mo + j) * 4) + oc % 4;
}

std::string gemm_kernel(const char* family, const Winograd3dPlan& p) {
  char name[64];
  std::snprintf(name, sizeof(name), "%s_nt%u_mo%u%s", family, p.tile.nt, p.tile.mo, p.fp16_weights ? "_f16w" : "");
  return name;
}

// The transposed form: no gather, one GEMM dispatch per weight chunk. The kernel sees one point
// and 8 blocks per output block, parity fastest ([block][point][C4in][4][MO] read as
// [block * 8 + point][C4in][4][MO]): the 8 parities of a tile group follow each other and read
// the same input while it is in cache, and V's point stride never arises.
Status record_transposed(vk::GraphBuilder& g, const Winograd3dPlan& p, const Conv3dOptions& opt, vk::View input,
                         std::span<const vk::View> weights, vk::View bias, vk::View residual, vk::View output) {
  const Conv3dShape& s = p.shape;
  const std::string gemm = gemm_kernel("conv_transpose3d_gemm", p);
  const uint32_t tile_groups = vk::div_up(p.tiles, uint64_t(kLocalSize) * p.tile.nt);
  const uint64_t in_bytes = conv3d_input_bytes(s), out_bytes = conv3d_output_bytes(s), bias_bytes = p.packed_bias_floats() * 4;
  const vk::SpecConstants spec{g.context().features().subgroup_size, static_cast<uint32_t>(opt.act),
                               static_cast<uint32_t>(opt.residual)};
  for (size_t i = 0; i < p.chunks.size(); ++i) {
    // V = the input volume, one chunk of k4 rows of `tiles` cells.
    const ScatterPush push{{p.k4, p.k4, p.tiles, p.tiles, c4(s.cout), 1, p.chunks.first[i] * p.points}, s.y, s.z};
    const vk::Arg args[] = {vk::in(input, in_bytes), vk::in(weights[i], p.chunks.bytes(i)), vk::out(output, out_bytes),
                            vk::in(bias, bias_bytes),
                            opt.residual != Residual::kNone ? vk::in(residual, out_bytes) : vk::in(bias, bias_bytes)};
    EP_RETURN_IF_ERROR(
        g.dispatch(gemm.c_str(), spec, args, &push, sizeof(push), {p.chunks.count[i] * p.points, tile_groups, 1}));
  }
  return Status::ok();
}

// out = act(bias + sum W x + residual), as the fused store applies it.
float fused_store(double acc, const Conv3dOptions& opt, const float* res, uint64_t oi) {
  if (opt.residual == Residual::kBeforeActivation) acc += res[oi];
  float r = activate(static_cast<float>(acc), opt.act);
  if (opt.residual == Residual::kAfterActivation) r += res[oi];
  return r;
}

// The transposed form: each input cell, through parity point (a, b, c)'s weights, gives output
// cell (2x + a, 2y + b, 2z + c).
void transposed_reference(const Winograd3dPlan& p, const Conv3dOptions& opt, const float* in, std::span<const float> pw,
                          std::span<const float> pb, const float* res, float* out) {
  const Conv3dShape& s = p.shape;
  const uint64_t cells_in = p.tiles, cells = 8 * cells_in;
  for (uint32_t o = 0; o < s.cout; ++o) {
    for (uint64_t t = 0; t < cells_in; ++t) {
      const uint32_t x = uint32_t(t / (uint64_t(s.y) * s.z)), y = uint32_t(t / s.z % s.y), z = uint32_t(t % s.z);
      for (uint32_t point = 0; point < p.points; ++point) {
        double acc = pb[o];
        for (uint32_t i = 0; i < s.cin; ++i) acc += double(pw[packed_index(p, o, i, point)]) * in[i * cells_in + t];
        const uint64_t cell = ((2ull * x + point / 4) * 2 * s.y + 2 * y + point / 2 % 2) * 2 * s.z + 2 * z + point % 2;
        out[o * cells + cell] = fused_store(acc, opt, res, o * cells + cell);
      }
    }
  }
}

}  // namespace

bool conv3d_gemm_shape(const Conv3dShape& s) {
  const bool kernel = s.transposed ? s.kernel == 2 && s.pad == 0 : (s.kernel == 3 || s.kernel == 1) && s.pad == s.kernel / 2;
  return kernel && s.stride == 2 && s.cin && s.cout && s.x && s.y && s.z;
}

std::span<const Winograd3dTile> conv3d_gemm_tiles() { return kBuilt; }

Winograd3dTile conv3d_gemm_tile(const Conv3dShape& s, Winograd3dTile requested) {
  if (requested.nt && requested.mo) return requested;
  // bench_conv3d at the official shapes (768 -> 1536 at 20 x 20 x 8 out, 1536 -> 3072 at
  // 10 x 10 x 4): 2 tiles x 4 output vec4s as fast as or faster than the others built. The
  // transposed ones (1536 -> 768 from 20 x 20 x 8, 3072 -> 1536 from 10 x 10 x 4): 2 x 8, as
  // fast as 2 x 4 or faster (by up to 23 %) in two sweeps.
  if (s.transposed) return {2, 8};
  return {2, 4};
}

Expected<Winograd3dPlan> plan_conv3d_gemm(const vk::DeviceLimits& lim, const vk::DeviceFeatures& f, const Conv3dShape& s,
                                          bool fp16, Winograd3dTile requested) {
  auto refuse = [](const char* why) { return Status::error(StatusCode::kUnsupported, "conv3d_gemm: %s", why); };
  if (!conv3d_gemm_shape(s)) return refuse("only stride-2 3x3x3 and 1x1x1 and k2 s2 transposed convolutions");
  if (!f.subgroup_shuffle || f.subgroup_size == 0 || kLocalSize % f.subgroup_size) return refuse("no subgroup shuffles");
  if (!f.texel_rgba32f || (fp16 && !f.texel_rgba32ui)) return refuse("no texel buffers of the formats it reads");
  Winograd3dPlan p;
  p.shape = s;
  p.fp16_weights = fp16;
  p.tile = conv3d_gemm_tile(s, requested);
  if (std::none_of(std::begin(kBuilt), std::end(kBuilt), [&](Winograd3dTile t) { return t.nt == p.tile.nt && t.mo == p.tile.mo; })) {
    return refuse("no such GEMM tile variant");
  }
  // Strided: one point, a tile per output cell. Transposed: a point per output parity, a tile per
  // input cell, and the input volume itself as every point's operand.
  p.points = s.transposed ? s.taps() : 1;
  p.shared_v = s.transposed;
  p.k4 = s.transposed ? c4(s.cin) : s.taps() * c4(s.cin);
  if (s.transposed) p.tx = s.x, p.ty = s.y, p.tz = s.z;
  else p.tx = s.out_x(), p.ty = s.out_y(), p.tz = s.out_z();
  p.tiles = p.tx * p.ty * p.tz;
  const uint64_t texel_bytes = lim.max_texel_buffer_elements * 16, store = lim.max_storage_buffer_range;
  if (conv3d_input_bytes(s) > texel_bytes || conv3d_output_bytes(s) > store) return refuse("the volumes exceed one binding");
  // Weight chunks within one storage binding as well, as ops/conv3d's (its readers see the same
  // tensor sizes; devices with small bindings split them).
  EP_RETURN_IF_ERROR(split_winograd3d_gemm(lim, p, std::min(texel_bytes, store)));
  return p;
}

Status pack_conv3d_gemm_weight_rows(const Winograd3dPlan& p, const float* rows, uint32_t first_block,
                                    uint32_t block_count, std::span<float> pw) {
  if (uint64_t(first_block) + block_count > p.blocks || pw.size() != block_count * p.block_floats()) {
    return Status(StatusCode::kInvalidArgument, "conv3d_gemm: packed weight buffer has the wrong size");
  }
  std::memset(pw.data(), 0, pw.size_bytes());
  const Conv3dShape& s = p.shape;
  const uint64_t skip = first_block * p.block_floats();
  const auto [o_begin, o_end] = winograd3d_block_channels(p, first_block, block_count);
  for (uint32_t o = o_begin; o < o_end; ++o) {
    for (uint32_t i = 0; i < s.cin; ++i) {
      // Conv3d rows [O][I][taps]; ConvTranspose3d [I][O][taps], O the blocks' channels alone.
      const uint64_t row = s.transposed ? uint64_t(i) * (o_end - o_begin) + (o - o_begin) : uint64_t(o - o_begin) * s.cin + i;
      const float* g = rows + row * s.taps();
      for (uint32_t tap = 0; tap < s.taps(); ++tap) pw[packed_index(p, o, i, tap) - skip] = g[tap];
    }
  }
  return Status::ok();
}

Status pack_conv3d_gemm_weights(const Winograd3dPlan& p, const float* wt, uint32_t first_block, uint32_t block_count,
                                std::span<float> pw) {
  const Conv3dShape& s = p.shape;
  const auto [o_begin, o_end] = winograd3d_block_channels(p, first_block, block_count);
  if (!s.transposed) return pack_conv3d_gemm_weight_rows(p, wt + uint64_t(o_begin) * s.cin * s.taps(), first_block, block_count, pw);
  // [I][O][taps]: the blocks' channels of every input channel, one run each.
  const uint64_t run = uint64_t(o_end - o_begin) * s.taps();
  std::vector<float> rows(run * s.cin);
  for (uint32_t i = 0; i < s.cin; ++i) std::copy_n(wt + (uint64_t(i) * s.cout + o_begin) * s.taps(), run, rows.data() + i * run);
  return pack_conv3d_gemm_weight_rows(p, rows.data(), first_block, block_count, pw);
}

Status record_conv3d_gemm(vk::GraphBuilder& g, const Winograd3dPlan& p, const Conv3dOptions& opt, vk::View input,
                          std::span<const vk::View> weights, vk::View bias, vk::View residual, vk::View output) {
  if (opt.residual != Residual::kNone && !residual.valid()) {
    return Status(StatusCode::kInvalidArgument, "conv3d_gemm: residual add without a residual");
  }
  if (weights.size() != p.chunks.size() || p.chunks.size() == 0) {
    return Status(StatusCode::kInvalidArgument, "conv3d_gemm: one weight view per chunk");
  }
  const Conv3dShape& s = p.shape;
  if (s.transposed) return record_transposed(g, p, opt, input, weights, bias, residual, output);
  const vk::View v = g.tensor("conv3d_gemm gathered input", p.v_bytes(), vk::MemoryCategory::kActivations);
  const uint64_t v_chunk = uint64_t(p.cc) * p.tpad * 16;
  for (uint32_t k0 = 0, i = 0; k0 < p.k4; k0 += p.cc, ++i) {
    const uint32_t count = std::min(p.cc, p.k4 - k0);
    const GatherPush push{s.x, s.y, s.z, p.tx, p.ty, p.tz, s.kernel, s.stride, s.pad, p.tpad, c4(s.cin), k0, count};
    const vk::Arg args[] = {vk::in(input, conv3d_input_bytes(s)), vk::out(v.at(i * v_chunk), v_chunk)};
    EP_RETURN_IF_ERROR(g.dispatch("conv3d_gather", {}, args, &push, sizeof(push),
                                  {vk::div_up(uint64_t(p.tiles), kLocalSize), count, 1}));
  }
  const std::string gemm = gemm_kernel("conv3d_gemm", p);
  const uint32_t tile_groups = vk::div_up(p.tiles, uint64_t(kLocalSize) * p.tile.nt);
  const uint64_t out_bytes = conv3d_output_bytes(s), bias_bytes = p.packed_bias_floats() * 4;
  const vk::SpecConstants spec{g.context().features().subgroup_size, static_cast<uint32_t>(opt.act),
                               static_cast<uint32_t>(opt.residual)};
  for (size_t i = 0; i < p.chunks.size(); ++i) {
    const Winograd3dGemmPush push{p.k4, p.cc, p.tpad, p.tiles, c4(s.cout), 1, p.chunks.first[i]};
    const vk::Arg args[] = {vk::in(v, p.v_bytes()), vk::in(weights[i], p.chunks.bytes(i)), vk::out(output, out_bytes),
                            vk::in(bias, bias_bytes),
                            opt.residual != Residual::kNone ? vk::in(residual, out_bytes) : vk::in(bias, bias_bytes)};
    EP_RETURN_IF_ERROR(g.dispatch(gemm.c_str(), spec, args, &push, sizeof(push), {p.chunks.count[i], tile_groups, 1}));
  }
  return Status::ok();
}

void conv3d_gemm_reference(const Winograd3dPlan& p, const Conv3dOptions& opt, const float* in,
                           std::span<const float> pw, std::span<const float> pb, const float* res, float* out) {
  const Conv3dShape& s = p.shape;
  if (s.transposed) return transposed_reference(p, opt, in, pw, pb, res, out);
  const uint64_t cells_in = uint64_t(s.x) * s.y * s.z, cells = uint64_t(p.tiles);
  for (uint32_t o = 0; o < s.cout; ++o) {
    for (uint32_t ox = 0; ox < p.tx; ++ox) {
      for (uint32_t oy = 0; oy < p.ty; ++oy) {
        for (uint32_t oz = 0; oz < p.tz; ++oz) {
          double acc = pb[o];
          const uint32_t k = s.kernel;
          for (uint32_t tap = 0; tap < s.taps(); ++tap) {
            const int x = int(ox * s.stride + tap / (k * k)) - int(s.pad), y = int(oy * s.stride + tap / k % k) - int(s.pad);
            const int z = int(oz * s.stride + tap % k) - int(s.pad);
            if (x < 0 || x >= int(s.x) || y < 0 || y >= int(s.y) || z < 0 || z >= int(s.z)) continue;
            const uint64_t cell = (uint64_t(x) * s.y + y) * s.z + z;
            for (uint32_t i = 0; i < s.cin; ++i) acc += double(pw[packed_index(p, o, i, tap)]) * in[i * cells_in + cell];
          }
          const uint64_t oi = o * cells + (uint64_t(ox) * p.ty + oy) * p.tz + oz;
          out[oi] = fused_store(acc, opt, res, oi);
        }
      }
    }
  }
}

}  // namespace ep::ops
