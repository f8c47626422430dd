// Sparse 3D convolution over a kernel map (ops/kernel_map.h), MinkowskiEngine semantics:
// out[o] = act(bias + sum_k W[k]^T in[nbr[o][k]] (+ residual[o])). Weights come in ME's layout
// [K][Cin][Cout] with batch norm folded (models/FORMAT.md) and are packed once at start-up.
// Feature rows are [rows][C] floats with C padded to a multiple of 4. Output rows are counted
// on the device; every counted row gets the bias (rows without neighbours included).
#pragma once

#include <cstdint>
#include <span>
#include <string_view>

#include "embodied/core/status.h"
#include "embodied/ops/activation.h"
#include "embodied/vk/graph.h"

namespace ep::ops {

struct SparseConvTile {
  uint32_t rows = 0, ocv = 0;  // {0, 0} = automatic
};

struct SparseConvParams {
  uint32_t volume = 27;  // kernel map entries per row (27, 8 or 1)
  uint32_t cin = 0, cout = 0;
  Activation act = Activation::kNone;
  bool residual = false;
  uint32_t out_capacity = 0;
  uint32_t out_count_index = 0;  // counts[] slot with the output rows
  SparseConvTile tile;
  bool shared_weights = true;
  bool identity = false;  // volume 1 on the same rows (a per-row linear layer): nbr unused
  bool texel = true;      // read input rows and weights through texel buffers when they fit
  // kFused: one output-stationary kernel over every offset (shaders/sparse_conv.comp).
  // kGatherGemm: per offset, a GEMM over the rows that have that neighbour, added into the
  // output (shaders/sparse_gemm.comp; 4 + volume dispatches, a list per offset). Both take
  // the same packed weights. kAuto: the faster per shape (sparse_conv_algorithm).
  enum class Algorithm : uint32_t { kAuto = 0, kFused, kGatherGemm } algorithm = Algorithm::kAuto;
  // The kernel map is over generated children (2 x 2 x 2 blocks, as the FCAF3D head's levels
  // are): some 15 of 27 taps per row against a surface's 9 to 11, so the fused kernel, which
  // walks every tap a subgroup has, wastes less than on a surface. kAuto reads it.
  bool generated_map = false;
  // Bench-only: a variant of the gather-GEMM kernel picked by the suffix of its name (the
  // probes of bench_sparse_gemm_probe.shaders.cmake); empty: the kernel itself.
  std::string_view gemm_kernel_suffix;
};

// kAuto resolved (identity convolutions are always fused).
SparseConvParams::Algorithm sparse_conv_algorithm(const SparseConvParams& p);

SparseConvTile sparse_conv_tile(const SparseConvParams& p);

// Whether record_sparse_conv reads the input rows and weights through texel buffers (faster on
// lavapipe, see docs/lavapipe-performance.md): p.texel, RGBA32F uniform texel buffers on the
// device, the input binding (`input_bytes` from its offset) and one output block of weights
// within maxTexelBufferElements, both views at texel-aligned offsets (block boundaries too,
// when the weights are split over dispatches). Storage buffers otherwise.
bool sparse_conv_texel_path(const vk::DeviceLimits& limits, const vk::DeviceFeatures& features,
                            const SparseConvParams& p, uint64_t input_offset, uint64_t input_bytes,
                            uint64_t weights_offset);
uint64_t sparse_conv_packed_weight_floats(const SparseConvParams& p);
uint64_t sparse_conv_packed_bias_floats(const SparseConvParams& p);
uint64_t sparse_feature_bytes(uint32_t rows, uint32_t channels);  // rows x C4 x 16

// weight_kio: [volume][cin][cout]; bias: [cout] or null.
Status pack_sparse_conv_weights(const SparseConvParams& p, const float* weight_kio, const float* bias,
                                std::span<float> packed_weights, std::span<float> packed_bias);

Status record_sparse_conv(vk::GraphBuilder& g, const SparseConvParams& p, vk::View input, vk::View nbr,
                          vk::View weights, vk::View bias, vk::View residual, vk::View output, vk::View counts);

// Reference on unpadded [rows][C] features; rows = nbr.size() / volume.
void sparse_conv_reference(const SparseConvParams& p, std::span<const uint32_t> nbr, const float* input,
                           const float* weight_kio, const float* bias, const float* residual, float* output);

}  // namespace ep::ops
