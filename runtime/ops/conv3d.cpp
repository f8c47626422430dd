#include "embodied/ops/conv3d.h"

#include <algorithm>
#include <cstdio>
#include <cstring>

#include "embodied/ops/conv2d.h"

namespace ep::ops {
namespace {

constexpr uint32_t kLocalSize = 64;

struct Push {
  uint32_t c4in, xi, yi, zi;
  uint32_t c4out, xo, yo, zo;
  uint32_t pad;
  uint32_t tiles_z;
  uint32_t block_offset;
};

struct PushTransposed {
  uint32_t c4in, xi, yi, zi;
  uint32_t c4out;
  uint32_t tiles_z;
  uint32_t block_offset;
};

bool has_variant(Conv3dTile t, bool transposed) {
  if (transposed) return t.pz == 4 && t.ocv == 2;
  return (t.pz == 4 && t.ocv == 2) || (t.pz == 2 && t.ocv == 4) || (t.pz == 4 && t.ocv == 4) || (t.pz == 1 && t.ocv == 4);
}

}  // namespace

Conv3dShape conv_transpose3d_shape(uint32_t cin, uint32_t x, uint32_t y, uint32_t z, uint32_t cout) {
  Conv3dShape s;
  s.cin = cin;
  s.x = x;
  s.y = y;
  s.z = z;
  s.cout = cout;
  s.kernel = 2;
  s.stride = 2;
  s.pad = 0;
  s.transposed = true;
  return s;
}

Conv3dTile conv3d_tile(const Conv3dShape& s, const Conv3dOptions& opt) {
  if (opt.tile.pz && opt.tile.ocv) return opt.tile;
  if (s.transposed || !opt.shared_weights) return {4, 2};
  // From bench_conv3d on lavapipe (neck shapes): 4 x 2 for the stride-1 3x3x3 convolutions, 2 x 4
  // for the stride-2 ones; one output column per lane over more channels when the kernel is 1.
  if (s.kernel == 1) return {1, 4};
  if (s.out_z() < 4 || s.stride == 2) return {2, 4};
  return {4, 2};
}

bool conv3d_texel_reads(const vk::DeviceLimits& lim, const vk::DeviceFeatures& f, const Conv3dShape& s,
                        const Conv3dOptions& opt, uint64_t input_offset, std::span<const vk::View> weights) {
  if (!opt.texel || !f.texel_rgba32f || (opt.fp16_weights && !f.texel_rgba32ui)) return false;
  const uint64_t align = std::max<uint64_t>(lim.min_texel_offset_alignment, 16);
  for (const vk::View& w : weights) {
    if (w.offset % align) return false;
  }
  return conv3d_input_bytes(s) <= lim.max_texel_buffer_elements * 16 && input_offset % align == 0;
}

uint64_t conv3d_volume_bytes(uint32_t channels, uint32_t x, uint32_t y, uint32_t z) {
  return uint64_t(c4(channels)) * x * y * z * 16;
}
uint64_t conv3d_input_bytes(const Conv3dShape& s) { return conv3d_volume_bytes(s.cin, s.x, s.y, s.z); }
uint64_t conv3d_output_bytes(const Conv3dShape& s) { return conv3d_volume_bytes(s.cout, s.out_x(), s.out_y(), s.out_z()); }
uint32_t conv3d_blocks(const Conv3dShape& s, Conv3dTile t) { return (c4(s.cout) + t.ocv - 1) / t.ocv; }
uint64_t conv3d_block_floats(const Conv3dShape& s, Conv3dTile t) {
  return uint64_t(c4(s.cin)) * s.taps() * t.ocv * 16;
}
uint64_t conv3d_packed_bias_floats(const Conv3dShape& s, Conv3dTile t) { return uint64_t(conv3d_blocks(s, t)) * t.ocv * 4; }

Expected<Conv3dChunks> conv3d_chunks(const Conv3dShape& s, Conv3dTile t, bool fp16, uint64_t max_binding) {
  Conv3dChunks c;
  c.block_bytes = conv3d_block_floats(s, t) * (fp16 ? 2 : 4);
  const uint64_t per = max_binding / c.block_bytes;
  if (per == 0) {
    return Status::error(StatusCode::kUnsupported, "conv3d: one output block (%llu bytes) exceeds a binding (%llu)",
                         static_cast<unsigned long long>(c.block_bytes), static_cast<unsigned long long>(max_binding));
  }
  const uint32_t blocks = conv3d_blocks(s, t);
  // Equal chunks (the last one smaller at most by one block's worth per chunk).
  const uint32_t n = static_cast<uint32_t>((blocks + per - 1) / per);
  const uint32_t each = (blocks + n - 1) / n;
  for (uint32_t first = 0; first < blocks; first += each) {
    c.first.push_back(first);
    c.count.push_back(std::min(each, blocks - first));
  }
  return c;
}

std::pair<uint32_t, uint32_t> conv3d_block_channels(const Conv3dShape& s, Conv3dTile t, uint32_t first_block,
                                                    uint32_t block_count) {
  const uint32_t per = t.ocv * 4;
  return {std::min(s.cout, first_block * per), std::min(s.cout, (first_block + block_count) * per)};
}

Status pack_conv3d_weight_blocks(const Conv3dShape& s, Conv3dTile t, const float* rows, uint32_t first_block,
                                 uint32_t block_count, std::span<float> pw) {
  const uint64_t bf = conv3d_block_floats(s, t);
  if (uint64_t(first_block) + block_count > conv3d_blocks(s, t) || pw.size() != block_count * bf) {
    return Status(StatusCode::kInvalidArgument, "conv3d: packed weight buffer has the wrong size");
  }
  std::memset(pw.data(), 0, pw.size_bytes());
  const uint32_t cin4 = c4(s.cin), taps = s.taps();
  const auto [o_begin, o_end] = conv3d_block_channels(s, t, first_block, block_count);
  const uint64_t skip = first_block * bf, n = o_end - o_begin;
  for (uint32_t o = o_begin; o < o_end; ++o) {
    const uint32_t oc4 = o / 4, lane = o % 4, block = oc4 / t.ocv, j = oc4 % t.ocv;
    for (uint32_t i = 0; i < s.cin; ++i) {
      const uint32_t c = i / 4, ci = i % 4;
      for (uint32_t k = 0; k < taps; ++k) {
        uint64_t vec;
        float v;
        if (s.transposed) {  // [I][O][2][2][2] -> [OCB][tap][C4in][OCV][4]
          vec = (((uint64_t(block) * taps + k) * cin4 + c) * t.ocv + j) * 4 + ci;
          v = rows[(uint64_t(i) * n + (o - o_begin)) * taps + k];
        } else {  // [O][I][k][k][k] -> [OCB][C4in][k][k][k][OCV][4]
          vec = (((uint64_t(block) * cin4 + c) * taps + k) * t.ocv + j) * 4 + ci;
          v = rows[(uint64_t(o - o_begin) * s.cin + i) * taps + k];
        }
        pw[vec * 4 + lane - skip] = v;
      }
    }
  }
  return Status::ok();
}

Status pack_conv3d_bias(const Conv3dShape& s, Conv3dTile t, const float* bias, std::span<float> pb) {
  if (pb.size() != conv3d_packed_bias_floats(s, t)) return Status(StatusCode::kInvalidArgument, "conv3d: packed bias has the wrong size");
  std::memset(pb.data(), 0, pb.size_bytes());
  for (uint32_t o = 0; o < s.cout; ++o) pb[o] = bias ? bias[o] : 0.f;  // [C4][4]: channel o at o
  return Status::ok();
}

Status pack_conv3d_weights(const Conv3dShape& s, Conv3dTile t, const float* wt, const float* bias, std::span<float> pw,
                           std::span<float> pb) {
  if (pw.size() != uint64_t(conv3d_blocks(s, t)) * conv3d_block_floats(s, t) || pb.size() != conv3d_packed_bias_floats(s, t)) {
    return Status(StatusCode::kInvalidArgument, "conv3d: packed weight buffers have the wrong size");
  }
  EP_RETURN_IF_ERROR(pack_conv3d_bias(s, t, bias, pb));
  return pack_conv3d_weight_blocks(s, t, wt, 0, conv3d_blocks(s, t), pw);
}

Status record_conv3d(vk::GraphBuilder& g, const Conv3dShape& s, const Conv3dOptions& opt, const Conv3dChunks& chunks,
                     vk::View input, std::span<const vk::View> weights, vk::View bias, vk::View residual,
                     vk::View output) {
  if (!s.cin || !s.cout || !s.x || !s.y || !s.z || !s.kernel || !s.stride) {
    return Status::error(StatusCode::kInvalidArgument, "conv3d: bad shape %u x %ux%ux%u -> %u", s.cin, s.x, s.y, s.z, s.cout);
  }
  if (s.transposed ? (s.kernel != 2 || s.stride != 2 || s.pad != 0)
                   : (s.kernel % 2 == 0 || s.x + 2 * s.pad < s.kernel || s.y + 2 * s.pad < s.kernel ||
                      s.z + 2 * s.pad < s.kernel)) {
    return Status::error(StatusCode::kInvalidArgument, "conv3d: unsupported kernel %u stride %u pad %u%s", s.kernel,
                         s.stride, s.pad, s.transposed ? " (transposed: k2 s2 p0 only)" : "");
  }
  if (opt.residual != Residual::kNone && !residual.valid()) {
    return Status(StatusCode::kInvalidArgument, "conv3d: residual add without a residual");
  }
  if (weights.size() != chunks.size() || chunks.size() == 0) {
    return Status(StatusCode::kInvalidArgument, "conv3d: one weight view per chunk");
  }
  const Conv3dTile t = conv3d_tile(s, opt);
  if (!has_variant(t, s.transposed)) {
    return Status::error(StatusCode::kUnsupported, "conv3d: no %u x %u tile variant", t.pz, t.ocv);
  }
  const vk::DeviceFeatures& f = g.context().features();
  const bool shared = opt.shared_weights && f.subgroup_shuffle && f.subgroup_size >= 4 && kLocalSize % f.subgroup_size == 0;
  if (!shared && !(t.pz == 4 && t.ocv == 2)) {
    return Status(StatusCode::kUnsupported, "conv3d: the plain (no subgroup shuffle) variant has the 4 x 2 tile only");
  }
  const bool texel = conv3d_texel_reads(g.context().limits(), f, s, opt, input.offset, weights);
  char shader[64];
  std::snprintf(shader, sizeof(shader), "%s_pz%u_oc%u%s%s%s", s.transposed ? "conv_transpose3d" : "conv3d", t.pz, t.ocv,
                opt.fp16_weights ? "_f16w" : "", texel ? "_texel" : "", shared ? "" : "_plain");
  const uint64_t in_bytes = conv3d_input_bytes(s), out_bytes = conv3d_output_bytes(s);
  const uint64_t bias_bytes = conv3d_packed_bias_floats(s, t) * 4;
  const uint32_t sg = shared ? f.subgroup_size : 1u;
  for (size_t i = 0; i < chunks.size(); ++i) {
    const vk::Arg args[] = {
        vk::in(input, in_bytes),
        vk::in(weights[i], chunks.bytes(i)),
        vk::in(bias, bias_bytes),
        opt.residual != Residual::kNone ? vk::in(residual, out_bytes) : vk::in(bias, bias_bytes),
        vk::out(output, out_bytes),
    };
    if (s.transposed) {
      const uint32_t tiles_z = (s.z + t.pz - 1) / t.pz;
      PushTransposed push{c4(s.cin), s.x, s.y, s.z, c4(s.cout), tiles_z, chunks.first[i]};
      const vk::SpecConstants spec{static_cast<uint32_t>(opt.act), static_cast<uint32_t>(opt.residual), sg};
      EP_RETURN_IF_ERROR(g.dispatch(shader, spec, args, &push, sizeof(push),
                                    {vk::div_up(uint64_t(s.x) * s.y * tiles_z, kLocalSize), chunks.count[i], 8}));
    } else {
      const uint32_t xo = s.out_x(), yo = s.out_y(), zo = s.out_z();
      const uint32_t tiles_z = (zo + t.pz - 1) / t.pz;
      Push push{c4(s.cin), s.x, s.y, s.z, c4(s.cout), xo, yo, zo, s.pad, tiles_z, chunks.first[i]};
      const vk::SpecConstants spec{s.kernel, s.stride, static_cast<uint32_t>(opt.act), static_cast<uint32_t>(opt.residual), sg};
      EP_RETURN_IF_ERROR(g.dispatch(shader, spec, args, &push, sizeof(push),
                                    {vk::div_up(uint64_t(xo) * yo * tiles_z, kLocalSize), chunks.count[i], 1}));
    }
  }
  return Status::ok();
}

void conv3d_reference(const Conv3dShape& s, const Conv3dOptions& opt, const float* in, const float* wt, const float* bias,
                      const float* res, float* out) {
  const uint32_t xo = s.out_x(), yo = s.out_y(), zo = s.out_z();
  const uint64_t cells_in = uint64_t(s.x) * s.y * s.z, cells_out = uint64_t(xo) * yo * zo;
  const uint32_t k = s.kernel;
  for (uint32_t o = 0; o < s.cout; ++o) {
    for (uint32_t ox = 0; ox < xo; ++ox) {
      for (uint32_t oy = 0; oy < yo; ++oy) {
        for (uint32_t oz = 0; oz < zo; ++oz) {
          double acc = bias ? bias[o] : 0.0;
          if (s.transposed) {
            const uint32_t ix = ox / 2, iy = oy / 2, iz = oz / 2;
            const uint32_t tap = ((ox % 2) * 2 + oy % 2) * 2 + oz % 2;
            for (uint32_t i = 0; i < s.cin; ++i) {
              acc += double(in[i * cells_in + (uint64_t(ix) * s.y + iy) * s.z + iz]) *
                     wt[(uint64_t(i) * s.cout + o) * 8 + tap];
            }
          } else {
            for (uint32_t i = 0; i < s.cin; ++i) {
              for (uint32_t kx = 0; kx < k; ++kx) {
                const int ix = int(ox * s.stride + kx) - int(s.pad);
                if (ix < 0 || ix >= int(s.x)) continue;
                for (uint32_t ky = 0; ky < k; ++ky) {
                  const int iy = int(oy * s.stride + ky) - int(s.pad);
                  if (iy < 0 || iy >= int(s.y)) continue;
                  for (uint32_t kz = 0; kz < k; ++kz) {
                    const int iz = int(oz * s.stride + kz) - int(s.pad);
                    if (iz < 0 || iz >= int(s.z)) continue;
                    acc += double(in[i * cells_in + (uint64_t(ix) * s.y + iy) * s.z + iz]) *
                           wt[((uint64_t(o) * s.cin + i) * k + kx) * k * k + ky * k + kz];
                  }
                }
              }
            }
          }
          const uint64_t oi = o * cells_out + (uint64_t(ox) * yo + oy) * zo + oz;
          if (opt.residual == Residual::kBeforeActivation) acc += res[oi];
          float v = activate(static_cast<float>(acc), opt.act);
          if (opt.residual == Residual::kAfterActivation) v += res[oi];
          out[oi] = v;
        }
      }
    }
  }
}

void cxyz_to_c4(uint32_t c, uint64_t cells, const float* in, float* out) { nchw_to_c4(1, c, 1, uint32_t(cells), in, out); }
void c4_to_cxyz(uint32_t c, uint64_t cells, const float* in, float* out) { c4_to_nchw(1, c, 1, uint32_t(cells), in, out); }

}  // namespace ep::ops
