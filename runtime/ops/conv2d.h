// 2D convolution on the C4 layout ([N][C/4][H][W][4] floats), with batch-norm folded into
// weights and bias, optional residual add (before the activation) and fused activation.
//
// Weights are packed once at start-up (pack_conv2d_weights) from PyTorch's [Cout][Cin][kh][kw]
// into the layout of the algorithm the op will use (conv2d_algorithm):
//  - direct: the shader's blocked layout. When the packed weights exceed one binding, the op
//    splits them over several dispatches by output-channel blocks. Input and weights are read
//    through texel buffers where they fit (faster on lavapipe), storage buffers otherwise.
//  - Winograd F(4x4, 3x3) or F(2x2, 3x3) for 3x3 kernels at stride 1: the weights transformed
//    once (U = G g G^T, in double precision) into (M + 2)^2 weight sets of a 1x1 convolution;
//    each run transforms the input tiles, multiplies with the 1x1 kernel (one batch item per
//    transformed position), and transforms back with bias, residual and activation
//    (shaders/winograd.comp). 2.25x (F2) or 4x (F4) fewer multiplies than the direct kernel.
//  - gathered GEMM (any kernel; chosen for the strided ones where it measured faster): a gather
//    (shaders/conv2d_gather.comp) writes each output pixel's taps x input vec4s, zeros in the
//    padding, as the input of the direct kernel's 1x1 variant, which runs the convolution as one
//    GEMM of depth C4in x KH x KW with bias, residual and activation. The weights pack as for
//    the direct kernel, with the 1x1 variant's tile. The operand is an activation of the graph.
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

enum class Conv2dAlgorithm : uint32_t { kAuto = 0, kDirect, kWinograd2, kWinograd4, kGatherGemm };

struct Conv2dOptions {
  Activation act = Activation::kNone;
  bool residual = false;  // out = act(conv(x) + bias + residual)
  Conv2dTile tile;        // benchmarks force variants; packing must use the same tile
  bool shared_weights = true;  // false forces the variant without subgroup shuffles
  bool texel = true;           // read input and weights through texel buffers when they fit
  Conv2dAlgorithm algorithm = Conv2dAlgorithm::kAuto;  // kAuto: conv2d_algorithm() decides
};

// kAuto resolved: Winograd F(4x4) for 3x3 kernels at stride 1 with at least 64 input and output
// channels, the gathered GEMM for 3x3 kernels at stride 2 with at least 128 (measured fastest on
// lavapipe, docs/lavapipe-performance.md), the direct kernel otherwise. A forced Winograd on another shape is refused by record_conv2d.
Conv2dAlgorithm conv2d_algorithm(const Conv2dShape& s, const Conv2dOptions& opt);
bool conv2d_winograd_fits(const Conv2dShape& s);  // 3x3, stride 1
// Bytes of the gathered GEMM operand (the activation kGatherGemm declares).
uint64_t conv2d_gathered_bytes(const Conv2dShape& s);

// The tile of the direct kernel record_conv2d uses (for Winograd and the gathered GEMM: of its 1x1 GEMM).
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
// Floats of the packed weights and bias for the algorithm and tile these options give.
uint64_t conv2d_packed_weight_floats(const Conv2dShape& s, const Conv2dOptions& opt);
uint64_t conv2d_packed_bias_floats(const Conv2dShape& s, const Conv2dOptions& opt);

// Packs [Cout][Cin][kh][kw] weights and [Cout] bias (may be null = 0) for these options.
Status pack_conv2d_weights(const Conv2dShape& s, const Conv2dOptions& opt, const float* weight_oihw,
                           const float* bias, std::span<float> packed_weights, std::span<float> packed_bias);

// Folds an inference batch norm into a convolution: w' = w * g / sqrt(v + eps),
// b' = (b - mean) * g / sqrt(v + eps) + beta. `bias` may start at zero.
void fold_batch_norm(uint32_t cout, uint32_t weights_per_output, float* weight, float* bias, const float* gamma,
                     const float* beta, const float* mean, const float* var, float eps);

// Records the convolution. `weights` and `bias` hold pack_conv2d_weights() output for the
// same options; `residual` is used when opt.residual. Winograd declares its two transformed
// tensors as activations of the graph, the gathered GEMM its operand.
Status record_conv2d(vk::GraphBuilder& g, const Conv2dShape& s, const Conv2dOptions& opt, vk::View input,
                     vk::View weights, vk::View bias, vk::View residual, vk::View output);

// Scalar reference on NCHW floats (no C4 padding).
void conv2d_reference(const Conv2dShape& s, const Conv2dOptions& opt, const float* input_nchw,
                      const float* weight_oihw, const float* bias, const float* residual_nchw, float* output_nchw);

// NCHW <-> C4 conversions (padding channels are zero).
void nchw_to_c4(uint32_t n, uint32_t c, uint32_t h, uint32_t w, const float* nchw, float* c4_out);
void c4_to_nchw(uint32_t n, uint32_t c, uint32_t h, uint32_t w, const float* c4_in, float* nchw);

}  // namespace ep::ops
