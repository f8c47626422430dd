#include "embodied/ops/conv2d.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <vector>

namespace ep::ops {
namespace {

struct Push {
  uint32_t c4in, h, w;
  uint32_t c4out, ho, wo;
  uint32_t pad_y, pad_x;
  uint32_t tiles_x;
  uint32_t block_offset;
  uint32_t w_batches;  // 1: one weight set for every image; else one per image (Winograd)
};

struct WinogradPush {
  uint32_t c4, h, w;
  uint32_t tiles_x, tiles, rows;
  uint32_t pad_y, pad_x;
};

struct GatherPush {
  uint32_t c4in, h, w;
  uint32_t ho, wo;
  uint32_t pad_y, pad_x;
};

constexpr uint32_t kLocalSize = 64;

uint32_t blocks(const Conv2dShape& s, Conv2dTile t) { return (c4(s.cout) + t.ocv - 1) / t.ocv; }
uint64_t block_weight_bytes(const Conv2dShape& s, Conv2dTile t) {
  return uint64_t((s.cin + 3) / 4) * s.kernel_h * s.kernel_w * t.ocv * 64;
}

uint32_t winograd_m(Conv2dAlgorithm a) { return a == Conv2dAlgorithm::kWinograd4 ? 4 : 2; }

// The Winograd convolution's GEMM as a batch of 1x1 convolutions: one image per transformed
// position, its pixels the tiles of every image.
Conv2dShape winograd_gemm_shape(const Conv2dShape& s, uint32_t m) {
  const uint32_t alpha = m + 2;
  Conv2dShape g;
  g.batch = alpha * alpha;
  g.cin = s.cin;
  g.cout = s.cout;
  g.height = 1;
  g.width = s.batch * ((s.out_height() + m - 1) / m) * ((s.out_width() + m - 1) / m);
  return g;
}

// The gathered-GEMM convolution as a 1x1 convolution over the gathered operand: one input
// vec4 per tap x input vec4, the output pixels as its pixels.
Conv2dShape gather_gemm_shape(const Conv2dShape& s) {
  Conv2dShape g;
  g.batch = s.batch;
  g.cin = c4(s.cin) * s.kernel_h * s.kernel_w * 4;
  g.cout = s.cout;
  g.height = s.out_height();
  g.width = s.out_width();
  return g;
}

bool is_winograd(Conv2dAlgorithm a) { return a == Conv2dAlgorithm::kWinograd2 || a == Conv2dAlgorithm::kWinograd4; }

Conv2dOptions gemm_options(const Conv2dOptions& opt) {
  Conv2dOptions o = opt;
  o.act = Activation::kNone;
  o.residual = false;
  o.algorithm = Conv2dAlgorithm::kDirect;
  return o;
}

// The transformed 3x3 kernel U = G g G^T, ALPHA x ALPHA, row-major.
void winograd_weights(uint32_t m, const float* g, double* u) {
  static const double g4[6][3] = {{1.0 / 4, 0, 0},           {-1.0 / 6, -1.0 / 6, -1.0 / 6}, {-1.0 / 6, 1.0 / 6, -1.0 / 6},
                                  {1.0 / 24, 1.0 / 12, 1.0 / 6}, {1.0 / 24, -1.0 / 12, 1.0 / 6}, {0, 0, 1}};
  static const double g2[4][3] = {{1, 0, 0}, {0.5, 0.5, 0.5}, {0.5, -0.5, 0.5}, {0, 0, 1}};
  const uint32_t alpha = m + 2;
  auto G = [&](uint32_t i, uint32_t k) { return m == 4 ? g4[i][k] : g2[i][k]; };
  double t[6][3];  // G g
  for (uint32_t i = 0; i < alpha; ++i)
    for (uint32_t k = 0; k < 3; ++k) {
      t[i][k] = 0;
      for (uint32_t j = 0; j < 3; ++j) t[i][k] += G(i, j) * g[j * 3 + k];
    }
  for (uint32_t i = 0; i < alpha; ++i)
    for (uint32_t j = 0; j < alpha; ++j) {
      double v = 0;
      for (uint32_t k = 0; k < 3; ++k) v += t[i][k] * G(j, k);
      u[i * alpha + j] = v;
    }
}

// The direct kernel, or the 1x1 GEMM of Winograd (w_batches weight sets, one per image).
Status record_direct(vk::GraphBuilder& g, const Conv2dShape& s, const Conv2dOptions& opt, uint32_t w_batches,
                     vk::View input, vk::View weights, vk::View bias, vk::View residual, vk::View output) {
  const Conv2dTile t = conv2d_tile(s, opt);
  const vk::DeviceFeatures& f = g.context().features();
  const uint32_t ho = s.out_height(), wo = s.out_width();
  const uint32_t tiles_x = (wo + t.px - 1) / t.px;
  // Small outputs (the Winograd GEMM of a 15 x 15 map has 16 rows) get smaller workgroups: the
  // shuffled-weight lanes past the end still do all the work.
  const uint32_t sg = std::max(f.subgroup_size, 1u);
  const uint32_t local = std::clamp((ho * tiles_x + sg - 1) / sg * sg, sg, kLocalSize);
  const bool shared = opt.shared_weights && f.subgroup_shuffle && f.subgroup_size >= 4 && local % f.subgroup_size == 0 &&
                      kLocalSize % f.subgroup_size == 0;
  const uint64_t block_bytes = block_weight_bytes(s, t) * w_batches;
  const uint32_t total_blocks = blocks(s, t);
  const vk::DeviceLimits& lim = g.context().limits();
  const uint64_t texel_limit = lim.max_texel_buffer_elements * 16;
  const bool texel = w_batches == 1 ? conv2d_texel_path(lim, f, s, opt, input.offset, weights.offset)
                                    : opt.texel && f.texel_rgba32f && conv2d_input_bytes(s) <= texel_limit &&
                                          block_bytes <= texel_limit;
  char shader[48];
  std::snprintf(shader, sizeof(shader), "conv2d_px%u_oc%u%s%s", t.px, t.ocv, texel ? "_texel" : "",
                shared ? "" : "_plain");
  const uint64_t max_range = texel ? texel_limit : lim.max_storage_buffer_range;
  const uint32_t blocks_per_dispatch = static_cast<uint32_t>(std::min<uint64_t>(total_blocks, max_range / block_bytes));
  if (blocks_per_dispatch == 0) {
    return Status::error(StatusCode::kUnsupported, "conv2d: one output block (%llu bytes) exceeds a binding",
                         static_cast<unsigned long long>(block_bytes));
  }
  const vk::SpecConstants spec{s.kernel_h, s.kernel_w, s.stride, static_cast<uint32_t>(opt.act), opt.residual ? 1u : 0u,
                               shared ? f.subgroup_size : 1u, local};
  const uint64_t in_bytes = conv2d_input_bytes(s), out_bytes = conv2d_output_bytes(s);
  const uint64_t bias_bytes = uint64_t(total_blocks) * t.ocv * 16;
  for (uint32_t first = 0; first < total_blocks; first += blocks_per_dispatch) {
    const uint32_t count = std::min(blocks_per_dispatch, total_blocks - first);
    Push push{c4(s.cin), s.height, s.width, c4(s.cout), ho, wo, s.pad_h, s.pad_w, tiles_x, first, w_batches};
    const vk::Arg args[] = {
        vk::in(input, in_bytes),
        vk::in(weights.at(first * block_bytes), count * block_bytes),
        vk::in(bias, bias_bytes),
        opt.residual ? vk::in(residual, out_bytes) : vk::in(bias, bias_bytes),
        vk::out(output, out_bytes),
    };
    EP_RETURN_IF_ERROR(g.dispatch(shader, spec, args, &push, sizeof(push),
                                  {vk::div_up(uint64_t(ho) * tiles_x, local), count, s.batch}));
  }
  return Status::ok();
}

Status record_winograd(vk::GraphBuilder& g, const Conv2dShape& s, const Conv2dOptions& opt, Conv2dAlgorithm a,
                       vk::View input, vk::View weights, vk::View bias, vk::View residual, vk::View output) {
  const uint32_t m = winograd_m(a), alpha = m + 2;
  const uint32_t ho = s.out_height(), wo = s.out_width();
  const uint32_t tiles_x = (wo + m - 1) / m, tiles = tiles_x * ((ho + m - 1) / m);
  const Conv2dShape gs = winograd_gemm_shape(s, m);
  const Conv2dOptions gopt = gemm_options(opt);
  const Conv2dTile t = conv2d_tile(gs, gopt);
  const uint64_t v_bytes = conv2d_input_bytes(gs), m_bytes = conv2d_output_bytes(gs);
  const uint64_t bias_bytes = uint64_t(blocks(gs, t)) * t.ocv * 16;  // the real bias
  const uint64_t zeros_at = (bias_bytes + 255) / 256 * 256;          // zeros for the GEMM, aligned
  const vk::DeviceFeatures& f = g.context().features();
  const vk::DeviceLimits& lim = g.context().limits();
  const uint64_t texel_limit = lim.max_texel_buffer_elements * 16;
  const uint64_t align = std::max<uint64_t>(lim.min_texel_offset_alignment, 16);
  const bool texel_in = opt.texel && f.texel_rgba32f && conv2d_input_bytes(s) <= texel_limit && input.offset % align == 0;
  const bool texel_m = opt.texel && f.texel_rgba32f && m_bytes <= texel_limit;
  const vk::View v = g.tensor("winograd V", v_bytes, vk::MemoryCategory::kActivations);
  const vk::View mt = g.tensor("winograd M", m_bytes, vk::MemoryCategory::kActivations);
  const uint32_t rows = gs.width;
  char shader[40];
  std::snprintf(shader, sizeof(shader), "winograd%u_input%s", m, texel_in ? "_texel" : "");
  const WinogradPush pin{c4(s.cin), s.height, s.width, tiles_x, tiles, rows, s.pad_h, s.pad_w};
  const vk::Arg in_args[] = {vk::in(input, conv2d_input_bytes(s)), vk::in(bias, bias_bytes), vk::in(bias, bias_bytes),
                             vk::out(v, v_bytes)};
  EP_RETURN_IF_ERROR(g.dispatch(shader, {0u, 0u}, in_args, &pin, sizeof(pin), {vk::div_up(tiles, 64), c4(s.cin), s.batch}));
  EP_RETURN_IF_ERROR(record_direct(g, gs, gopt, alpha * alpha, v, weights, bias.at(zeros_at), {}, mt));
  std::snprintf(shader, sizeof(shader), "winograd%u_output%s", m, texel_m ? "_texel" : "");
  const WinogradPush pout{c4(s.cout), ho, wo, tiles_x, tiles, rows, 0, 0};
  const uint64_t out_bytes = conv2d_output_bytes(s);
  const vk::Arg out_args[] = {vk::in(mt, m_bytes), vk::in(bias, bias_bytes),
                              opt.residual ? vk::in(residual, out_bytes) : vk::in(bias, bias_bytes),
                              vk::out(output, out_bytes)};
  return g.dispatch(shader, {static_cast<uint32_t>(opt.act), opt.residual ? 1u : 0u}, out_args, &pout, sizeof(pout),
                    {vk::div_up(tiles, 64), c4(s.cout), s.batch});
}

// The gather, then the 1x1 kernel on its output with the convolution's bias, residual and
// activation (the packed weights are the direct layout, which is the 1x1 layout of depth K).
Status record_gather_gemm(vk::GraphBuilder& g, const Conv2dShape& s, const Conv2dOptions& opt, vk::View input,
                          vk::View weights, vk::View bias, vk::View residual, vk::View output) {
  const Conv2dShape gs = gather_gemm_shape(s);
  Conv2dOptions gopt = opt;
  gopt.algorithm = Conv2dAlgorithm::kDirect;
  const uint64_t v_bytes = conv2d_gathered_bytes(s), in_bytes = conv2d_input_bytes(s);
  const vk::DeviceFeatures& f = g.context().features();
  const vk::DeviceLimits& lim = g.context().limits();
  const uint64_t align = std::max<uint64_t>(lim.min_texel_offset_alignment, 16);
  const bool texel_in = opt.texel && f.texel_rgba32f && in_bytes <= lim.max_texel_buffer_elements * 16 &&
                        input.offset % align == 0;
  if (v_bytes > lim.max_storage_buffer_range) {
    return Status::error(StatusCode::kUnsupported, "conv2d: the gathered operand (%llu bytes) exceeds a binding",
                         static_cast<unsigned long long>(v_bytes));
  }
  const vk::View v = g.tensor("conv2d gathered", v_bytes, vk::MemoryCategory::kActivations);
  const GatherPush push{c4(s.cin), s.height, s.width, gs.height, gs.width, s.pad_h, s.pad_w};
  const vk::Arg args[] = {vk::in(input, in_bytes), vk::out(v, v_bytes)};
  EP_RETURN_IF_ERROR(g.dispatch(texel_in ? "conv2d_gather_texel" : "conv2d_gather", {s.kernel_h, s.kernel_w, s.stride},
                                args, &push, sizeof(push),
                                {vk::div_up(uint64_t(gs.height) * gs.width, 64), c4(s.cin), s.batch}));
  return record_direct(g, gs, gopt, 1, v, weights, bias, residual, output);
}

}  // namespace

uint64_t conv2d_gathered_bytes(const Conv2dShape& s) { return conv2d_input_bytes(gather_gemm_shape(s)); }

uint32_t c4(uint32_t channels) { return (channels + 3) / 4; }

bool conv2d_winograd_fits(const Conv2dShape& s) { return s.kernel_h == 3 && s.kernel_w == 3 && s.stride == 1; }

Conv2dAlgorithm conv2d_algorithm(const Conv2dShape& s, const Conv2dOptions& opt) {
  if (opt.algorithm != Conv2dAlgorithm::kAuto) return opt.algorithm;
  // bench/bench_conv2d on lavapipe: F(4x4) is 2.4-3.9x the direct kernel from 64 channels on,
  // level at 32, 0.75x at 16 and 0.45x at 8 (the transforms' loads and stores and two extra
  // dispatches outweigh the multiplies saved).
  // The gathered GEMM, for 3x3 kernels at stride 2 from 128 channels on: 1.08-1.33x the direct
  // kernel at ResNet50's 128 at 120, 256 at 60 and 512 at 30; 0.6-0.7x at 64 and 32 channels
  // (too few output blocks and pixels to fill the cores); 0.9x on the 7x7 stem.
  const bool wide = std::min(s.cin, s.cout) >= 64;
  if (s.kernel_h == 3 && s.kernel_w == 3 && s.stride == 2 && std::min(s.cin, s.cout) >= 128) {
    return Conv2dAlgorithm::kGatherGemm;
  }
  return conv2d_winograd_fits(s) && wide ? Conv2dAlgorithm::kWinograd4 : Conv2dAlgorithm::kDirect;
}

Conv2dTile conv2d_tile(const Conv2dShape& s, const Conv2dOptions& opt) {
  if (opt.tile.px && opt.tile.ocv) return opt.tile;
  const Conv2dAlgorithm a = conv2d_algorithm(s, opt);
  if (a == Conv2dAlgorithm::kGatherGemm) return conv2d_tile(gather_gemm_shape(s), gemm_options(opt));
  if (a != Conv2dAlgorithm::kDirect) return conv2d_tile(winograd_gemm_shape(s, winograd_m(a)), gemm_options(opt));
  // From bench/bench_conv2d on lavapipe with texel reads (the default): 1x1 kernels favour 16
  // output vec4s per lane (2 pixels x 8), 3x3 kernels 2 x 2 (larger tiles spill), thin-input
  // stems 1 x 4. The storage-buffer fallback runs the same tiles.
  if (s.kernel_w == 1) return {2, 8};
  if (c4(s.cin) == 1) return {1, 4};
  return {2, 2};
}

bool conv2d_texel_path(const vk::DeviceLimits& lim, const vk::DeviceFeatures& f, const Conv2dShape& s,
                       const Conv2dOptions& opt, uint64_t input_offset, uint64_t weights_offset) {
  if (!opt.texel || !f.texel_rgba32f) return false;
  if (conv2d_algorithm(s, opt) == Conv2dAlgorithm::kGatherGemm) {  // the GEMM reads the aligned operand
    return conv2d_texel_path(lim, f, gather_gemm_shape(s), gemm_options(opt), 0, weights_offset);
  }
  const Conv2dTile t = conv2d_tile(s, opt);
  const uint64_t max_bytes = lim.max_texel_buffer_elements * 16;
  const uint64_t align = std::max<uint64_t>(lim.min_texel_offset_alignment, 16);
  const uint64_t block_bytes = block_weight_bytes(s, t);
  const bool split = uint64_t(blocks(s, t)) * block_bytes > max_bytes;
  return conv2d_input_bytes(s) <= max_bytes && block_bytes <= max_bytes && input_offset % align == 0 &&
         weights_offset % align == 0 && (!split || block_bytes % align == 0);
}

uint64_t conv2d_input_bytes(const Conv2dShape& s) { return uint64_t(s.batch) * c4(s.cin) * s.height * s.width * 16; }
uint64_t conv2d_output_bytes(const Conv2dShape& s) {
  return uint64_t(s.batch) * c4(s.cout) * s.out_height() * s.out_width() * 16;
}

uint64_t conv2d_packed_weight_floats(const Conv2dShape& s, const Conv2dOptions& opt) {
  const Conv2dAlgorithm a = conv2d_algorithm(s, opt);
  const Conv2dTile t = conv2d_tile(s, opt);
  if (!is_winograd(a)) return uint64_t(blocks(s, t)) * c4(s.cin) * s.kernel_h * s.kernel_w * t.ocv * 16;
  const Conv2dShape gs = winograd_gemm_shape(s, winograd_m(a));
  return uint64_t(gs.batch) * blocks(gs, t) * c4(s.cin) * t.ocv * 16;
}

uint64_t conv2d_packed_bias_floats(const Conv2dShape& s, const Conv2dOptions& opt) {
  const uint64_t one = uint64_t(blocks(s, conv2d_tile(s, opt))) * conv2d_tile(s, opt).ocv * 4;
  // Winograd: the bias of the output transform, then zeros (at a 256-byte boundary) for its GEMM.
  return !is_winograd(conv2d_algorithm(s, opt)) ? one : (one + 63) / 64 * 64 + one;
}

Status pack_conv2d_weights(const Conv2dShape& s, const Conv2dOptions& opt, const float* wt, const float* bias,
                           std::span<float> pw, std::span<float> pb) {
  if (pw.size() != conv2d_packed_weight_floats(s, opt) || pb.size() != conv2d_packed_bias_floats(s, opt)) {
    return Status(StatusCode::kInvalidArgument, "conv2d: packed weight buffers have the wrong size");
  }
  const Conv2dAlgorithm a = conv2d_algorithm(s, opt);
  if (is_winograd(a) && !conv2d_winograd_fits(s)) {
    return Status(StatusCode::kInvalidArgument, "conv2d: Winograd needs a 3x3 kernel at stride 1");
  }
  const Conv2dTile t = conv2d_tile(s, opt);
  std::memset(pw.data(), 0, pw.size_bytes());
  std::memset(pb.data(), 0, pb.size_bytes());
  const uint32_t cin4 = c4(s.cin), kh = s.kernel_h, kw = s.kernel_w;
  const uint32_t m = winograd_m(a), alpha = m + 2, positions = is_winograd(a) ? alpha * alpha : 1;
  double u[36];
  for (uint32_t o = 0; o < s.cout; ++o) {
    const uint32_t oc4 = o / 4, lane = o % 4, block = oc4 / t.ocv, j = oc4 % t.ocv;
    pb[oc4 * 4 + lane] = bias ? bias[o] : 0.f;
    for (uint32_t i = 0; i < s.cin; ++i) {
      const uint32_t c = i / 4, ci = i % 4;
      const float* g = wt + (uint64_t(o) * s.cin + i) * kh * kw;
      if (!is_winograd(a)) {  // direct, and the gathered GEMM's 1x1 layout of depth C4in x KH x KW
        for (uint32_t y = 0; y < kh; ++y) {
          for (uint32_t x = 0; x < kw; ++x) {
            const uint64_t vec = ((((uint64_t(block) * cin4 + c) * kh + y) * kw + x) * t.ocv + j) * 4 + ci;
            pw[vec * 4 + lane] = g[y * kw + x];
          }
        }
        continue;
      }
      // Layout of the batched 1x1 GEMM: [block][position][C4in][OCV][4] vec4s.
      winograd_weights(m, g, u);
      for (uint32_t xi = 0; xi < positions; ++xi) {
        const uint64_t vec = (((uint64_t(block) * positions + xi) * cin4 + c) * t.ocv + j) * 4 + ci;
        pw[vec * 4 + lane] = static_cast<float>(u[xi]);
      }
    }
  }
  return Status::ok();
}

void fold_batch_norm(uint32_t cout, uint32_t per_output, float* weight, float* bias, const float* gamma,
                     const float* beta, const float* mean, const float* var, float eps) {
  for (uint32_t o = 0; o < cout; ++o) {
    const float scale = gamma[o] / std::sqrt(var[o] + eps);
    for (uint32_t k = 0; k < per_output; ++k) weight[uint64_t(o) * per_output + k] *= scale;
    bias[o] = (bias[o] - mean[o]) * scale + beta[o];
  }
}

Status record_conv2d(vk::GraphBuilder& g, const Conv2dShape& s, const Conv2dOptions& opt, vk::View input,
                     vk::View weights, vk::View bias, vk::View residual, vk::View output) {
  if (!s.batch || !s.cin || !s.cout || !s.height || !s.width || !s.kernel_h || !s.kernel_w || !s.stride ||
      s.height + 2 * s.pad_h < s.kernel_h || s.width + 2 * s.pad_w < s.kernel_w) {
    return Status::error(StatusCode::kInvalidArgument, "conv2d: bad shape %ux%ux%u k%ux%u s%u", s.cin, s.height,
                         s.width, s.kernel_h, s.kernel_w, s.stride);
  }
  if (opt.residual && !residual.valid()) return Status(StatusCode::kInvalidArgument, "conv2d: residual add without a residual");
  const Conv2dAlgorithm a = conv2d_algorithm(s, opt);
  if (a == Conv2dAlgorithm::kDirect) return record_direct(g, s, opt, 1, input, weights, bias, residual, output);
  if (a == Conv2dAlgorithm::kGatherGemm) return record_gather_gemm(g, s, opt, input, weights, bias, residual, output);
  if (!conv2d_winograd_fits(s)) {
    return Status(StatusCode::kInvalidArgument, "conv2d: Winograd needs a 3x3 kernel at stride 1");
  }
  return record_winograd(g, s, opt, a, input, weights, bias, residual, output);
}

void conv2d_reference(const Conv2dShape& s, const Conv2dOptions& opt, const float* in, const float* wt,
                      const float* bias, const float* res, float* out) {
  const uint32_t ho = s.out_height(), wo = s.out_width();
  for (uint32_t n = 0; n < s.batch; ++n) {
    for (uint32_t o = 0; o < s.cout; ++o) {
      for (uint32_t oy = 0; oy < ho; ++oy) {
        for (uint32_t ox = 0; ox < wo; ++ox) {
          double acc = bias ? bias[o] : 0.0;
          for (uint32_t i = 0; i < s.cin; ++i) {
            for (uint32_t ky = 0; ky < s.kernel_h; ++ky) {
              const int iy = int(oy * s.stride + ky) - int(s.pad_h);
              if (iy < 0 || iy >= int(s.height)) continue;
              for (uint32_t kx = 0; kx < s.kernel_w; ++kx) {
                const int ix = int(ox * s.stride + kx) - int(s.pad_w);
                if (ix < 0 || ix >= int(s.width)) continue;
                acc += double(in[((uint64_t(n) * s.cin + i) * s.height + iy) * s.width + ix]) *
                       wt[((uint64_t(o) * s.cin + i) * s.kernel_h + ky) * s.kernel_w + kx];
              }
            }
          }
          const uint64_t oi = ((uint64_t(n) * s.cout + o) * ho + oy) * wo + ox;
          if (opt.residual) acc += res[oi];
          out[oi] = activate(static_cast<float>(acc), opt.act);
        }
      }
    }
  }
}

void nchw_to_c4(uint32_t n, uint32_t c, uint32_t h, uint32_t w, const float* src, float* dst) {
  const uint32_t cg = c4(c);
  std::memset(dst, 0, sizeof(float) * uint64_t(n) * cg * h * w * 4);
  for (uint32_t b = 0; b < n; ++b)
    for (uint32_t ch = 0; ch < c; ++ch)
      for (uint64_t p = 0; p < uint64_t(h) * w; ++p)
        dst[((uint64_t(b) * cg + ch / 4) * h * w + p) * 4 + ch % 4] = src[(uint64_t(b) * c + ch) * h * w + p];
}

void c4_to_nchw(uint32_t n, uint32_t c, uint32_t h, uint32_t w, const float* src, float* dst) {
  const uint32_t cg = c4(c);
  for (uint32_t b = 0; b < n; ++b)
    for (uint32_t ch = 0; ch < c; ++ch)
      for (uint64_t p = 0; p < uint64_t(h) * w; ++p)
        dst[(uint64_t(b) * c + ch) * h * w + p] = src[((uint64_t(b) * cg + ch / 4) * h * w + p) * 4 + ch % 4];
}

}  // namespace ep::ops
