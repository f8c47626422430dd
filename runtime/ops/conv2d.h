// 2D convolution on the C4 layout ([N][C/4][H][W][4] floats), with batch-norm folded into
// weights and bias, optional residual add (before the activation) and fused activation.
//
// Weights are packed once at start-up (pack_conv2d_weights) from PyTorch's [Cout][Cin][kh][kw]
// into the shader's blocked layout. When the packed weights exceed one binding, the op splits
// them over several dispatches by output-channel blocks. Input and weights are read through
// texel buffers where they fit (faster on lavapipe), through storage buffers otherwise.
#pragma once

#include <cstdint>
#include <span>

#include "embodied/core/status.h"
#include "embodied/ops/activation.h"
#include "embodied/vk/graph.h"

namespace ep::ops {

struct Conv2dShape {
  uint32_t batch = 1;
  uint32_t cin = 0, height = 0, width = 0;
  uint32_t cout = 0;
  uint32_t kernel_h = 1, kernel_w = 1;
  uint32_t stride = 1;
  uint32_t pad_h = 0, pad_w = 0;
  uint32_t out_height() const { return (height + 2 * pad_h - kernel_h) / stride + 1; }
  uint32_t out_width() const { return (width + 2 * pad_w - kernel_w) / stride + 1; }
};

// Tile variant of the shader: output pixels x output vec4s per invocation. {0, 0} = automatic.
struct Conv2dTile {
  uint32_t px = 0, ocv = 0;
};

struct Conv2dOptions {
  Activation act = Activation::kNone;
  bool residual = false;  // out = act(conv(x) + bias + residual)
  Conv2dTile tile;        // benchmarks force variants; packing must use the same tile
  bool shared_weights = true;  // false forces the variant without subgroup shuffles
  bool texel = true;           // read input and weights through texel buffers when they fit
};

// The tile record_conv2d uses for this shape and these options.
Conv2dTile conv2d_tile(const Conv2dShape& s, const Conv2dOptions& opt);

// Whether record_conv2d reads the input and weights through texel buffers: opt.texel, RGBA32F
// uniform texel buffers on the device, the input and one output block of weights within
// maxTexelBufferElements, and both views at texel-aligned offsets (a block boundary too, when
// the weights are split over dispatches). Otherwise it reads them through storage buffers.
bool conv2d_texel_path(const vk::DeviceLimits& limits, const vk::DeviceFeatures& features, const Conv2dShape& s,
                       const Conv2dOptions& opt, uint64_t input_offset, uint64_t weights_offset);

uint32_t c4(uint32_t channels);  // channels rounded up to vec4 groups
uint64_t conv2d_input_bytes(const Conv2dShape& s);
uint64_t conv2d_output_bytes(const Conv2dShape& s);
uint64_t conv2d_packed_weight_floats(const Conv2dShape& s, Conv2dTile t);
uint64_t conv2d_packed_bias_floats(const Conv2dShape& s, Conv2dTile t);

// Packs [Cout][Cin][kh][kw] weights and [Cout] bias (may be null = 0) for tile `t`.
Status pack_conv2d_weights(const Conv2dShape& s, Conv2dTile t, const float* weight_oihw, const float* bias,
                           std::span<float> packed_weights, std::span<float> packed_bias);

// Folds an inference batch norm into a convolution: w' = w * g / sqrt(v + eps),
// b' = (b - mean) * g / sqrt(v + eps) + beta. `bias` may start at zero.
void fold_batch_norm(uint32_t cout, uint32_t weights_per_output, float* weight, float* bias, const float* gamma,
                     const float* beta, const float* mean, const float* var, float eps);

// Records the convolution. `weights` and `bias` hold pack_conv2d_weights() output for the
// tile conv2d_tile(s, opt) returns; `residual` is used when opt.residual.
Status record_conv2d(vk::GraphBuilder& g, const Conv2dShape& s, const Conv2dOptions& opt, vk::View input,
                     vk::View weights, vk::View bias, vk::View residual, vk::View output);

// Scalar reference on NCHW floats (no C4 padding).
void conv2d_reference(const Conv2dShape& s, const Conv2dOptions& opt, const float* input_nchw,
                      const float* weight_oihw, const float* bias, const float* residual_nchw, float* output_nchw);

// NCHW <-> C4 conversions (padding channels are zero).
void nchw_to_c4(uint32_t n, uint32_t c, uint32_t h, uint32_t w, const float* nchw, float* c4_out);
void c4_to_nchw(uint32_t n, uint32_t c, uint32_t h, uint32_t w, const float* c4_in, float* nchw);

}  // namespace ep::ops
