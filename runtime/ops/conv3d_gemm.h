// Implicit GEMM for the strided convolutions of the occupancy neck (the first 3x3x3 convolution
// of levels 1 and 2 and its 1x1x1 shortcut): a gather writes, for every output cell, the input
// vec4 each of the T = 27 (or 1) taps reads (zeros outside the volume) as one GEMM operand
// V [T C4in][cells], and the Winograd GEMM kernel (shaders/winograd3d_gemm.comp, one point)
// multiplies it by the weights packed as [block][T C4in][4][MO] vec4, adding bias, residual and
// activation as it writes the output
// volume. The direct kernel (ops/conv3d) reuses a loaded weight over PZ outputs of one lane; the
// GEMM reuses it over NT x 64 cells and loads the operand once per NT outputs per MO vec4s.
// The plan is a Winograd3dPlan with points = 1, k4 = T C4in and one tile per output cell.
// The k2 s2 transposed convolution (out[:, 2x + a, 2y + b, 2z + c] = sum over cin of
// in[cin, x, y, z] W[cin, :, a, b, c]) is the same kernel with 8 points, one per output parity
// (a, b, c), each a 1x1x1 product of the input volume itself (no gather: shared_v, k4 = C4in,
// one tile per input cell) with that parity's weights, the store scattering each (input cell,
// parity) to its output cell with the bias, residual and activation. (The kernel runs it as one
// point with 8 weight blocks per output block, parity fastest.)
#pragma once

#include <cstdint>
#include <span>

#include "embodied/core/status.h"
#include "embodied/ops/conv3d.h"
#include "embodied/ops/winograd3d.h"
#include "embodied/vk/graph.h"

namespace ep::ops {

// Whether the GEMM form computes the shape (3x3x3 padding 1 or 1x1x1 padding 0, stride 2; or
// transposed, kernel 2, stride 2, padding 0).
bool conv3d_gemm_shape(const Conv3dShape& s);

Winograd3dTile conv3d_gemm_tile(const Conv3dShape& s, Winograd3dTile requested = {});
// Every GEMM tile built for this form.
std::span<const Winograd3dTile> conv3d_gemm_tiles();

// The plan, or kUnsupported where the shape, the device or its limits rule it out (callers then
// take the direct convolution). The bias is packed by pack_winograd3d_bias.
Expected<Winograd3dPlan> plan_conv3d_gemm(const vk::DeviceLimits& limits, const vk::DeviceFeatures& features,
                                          const Conv3dShape& s, bool fp16_weights, Winograd3dTile tile = {});

// Packs Conv3d [O][I][k][k][k] weights for output blocks [first_block, first_block + block_count)
// as [block][tap * C4in + ic / 4][ic % 4][MO] vec4 (block_count * plan.block_floats() floats);
// ConvTranspose3d [I][O][2][2][2] as [block][point = tap][C4in][4][MO] vec4, the same order.
Status pack_conv3d_gemm_weights(const Winograd3dPlan& plan, const float* weight, uint32_t first_block,
                                uint32_t block_count, std::span<float> packed);
// The same from the kernels of those blocks' output channels alone: `rows` holds [O][I][k][k][k]
// from output channel winograd3d_block_channels(plan, first_block).first on (transposed: [I][n][2][2][2],
// n the blocks' channels), so that a loader reads one piece of a layer at a time.
Status pack_conv3d_gemm_weight_rows(const Winograd3dPlan& plan, const float* rows, uint32_t first_block,
                                    uint32_t block_count, std::span<float> packed);

// Records the gather and the GEMM (opt: activation and residual mode): `weights[i]` holds chunk i
// of plan.chunks. V (plan.v_bytes()) is an activation of the graph; the transposed form records
// the GEMM alone, one dispatch per chunk.
Status record_conv3d_gemm(vk::GraphBuilder& g, const Winograd3dPlan& plan, const Conv3dOptions& opt, vk::View input,
                          std::span<const vk::View> weights, vk::View bias, vk::View residual, vk::View output);

// Scalar reference of the algorithm on unpadded [C][X][Y][Z] floats from all packed blocks (halves
// widened back to floats for fp16 storage), in double.
void conv3d_gemm_reference(const Winograd3dPlan& plan, const Conv3dOptions& opt, const float* input,
                           std::span<const float> packed_weights, std::span<const float> packed_bias,
                           const float* residual, float* output);

}  // namespace ep::ops
