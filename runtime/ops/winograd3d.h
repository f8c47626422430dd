// Winograd F(2x2x2, 3x3x3) for the stride-1, padding-1 3x3x3 convolutions of the occupancy
// neck: F(2, 3) along each axis, 64 multiplies per 2x2x2 outputs and input channel instead of
// 216 (3.375x fewer). Three dispatch kinds (shaders/winograd3d_*.comp):
//   1. input transform: each 4x4x4 input tile (stride 2) -> 64 values V = B^T d B per axis;
//   2. GEMM: per Winograd point, M = U V over the input channels (U: the transformed weights);
//   3. output transform: Y = A^T M A per axis, then bias, residual and activation (as conv3d).
// Weights are transformed once on the host at load (U = G g G^T per axis) and packed into output
// blocks of MO vec4s, fp32 or halves. V and M are activations of the graph; V is split into
// chunks of input channels and M into chunks of output blocks so that every write stays within
// one storage binding, and both are read as texel buffers. Layouts as ops/conv3d (C4 volumes).
#pragma once

#include <cstdint>
#include <span>
#include <string_view>
#include <utility>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/ops/conv3d.h"
#include "embodied/vk/graph.h"

namespace ep::ops {

// Tiles x output vec4s per GEMM invocation. {0, 0} = automatic.
struct Winograd3dTile {
  uint32_t nt = 0, mo = 0;
};

// Whether the shape is one the Winograd path computes (3x3x3, stride 1, padding 1, not transposed).
bool winograd3d_shape(const Conv3dShape& s);

// How a shape is tiled and split on a device.
// The GEMM stage also computes ops/conv3d_gemm's strided convolutions: one point, the taps x
// input vec4s as its input vec4s (k4), one output cell per tile.
struct Winograd3dPlan {
  Conv3dShape shape;
  Winograd3dTile tile;
  bool fp16_weights = false;
  uint32_t points = 64;             // GEMMs in the batch
  bool shared_v = false;            // every point reads one V (the transposed GEMM: its input volume)
  uint32_t k4 = 0;                  // input vec4s of each GEMM (c4(cin) here)
  uint32_t tx = 0, ty = 0, tz = 0;  // 2x2x2 output tiles per axis
  uint32_t tiles = 0, tpad = 0;     // tiles, and rounded up to 16 (256-byte rows)
  uint32_t cc = 0, c_chunks = 0;    // input vec4s per chunk of V, and chunks
  uint32_t blocks = 0;              // output blocks of tile.mo vec4s
  Conv3dChunks chunks;              // output blocks per GEMM dispatch (and weight tensor)
  uint32_t occ = 0;                 // output vec4s per chunk of M (its stride)
  uint64_t v_bytes() const { return uint64_t(c_chunks) * (shared_v ? 1 : points) * cc * tpad * 16; }
  uint64_t m_chunk_bytes() const { return uint64_t(points) * occ * tpad * 16; }
  uint64_t m_bytes() const { return chunks.size() * m_chunk_bytes(); }
  uint64_t block_floats() const { return uint64_t(points) * k4 * 4 * tile.mo * 4; }  // one output block's weights
  uint64_t packed_floats() const { return blocks * block_floats(); }
  uint64_t packed_bias_floats() const { return (uint64_t(shape.cout) + 3) / 4 * 4; }
  uint64_t weight_bytes() const;  // as stored (halves with fp16_weights), bias included
};

Winograd3dTile winograd3d_tile(const Conv3dShape& s, Winograd3dTile requested = {});
// Every GEMM tile built (plan_winograd3d refuses the others).
std::span<const Winograd3dTile> winograd3d_tiles();

// The plan, or kUnsupported where the shape, the device (subgroup shuffles, RGBA32F texel
// buffers, RGBA32UI ones for fp16 weights) or its limits rule the Winograd path out; callers then
// take the direct convolution.
Expected<Winograd3dPlan> plan_winograd3d(const vk::DeviceLimits& limits, const vk::DeviceFeatures& features,
                                         const Conv3dShape& s, bool fp16_weights, Winograd3dTile tile = {});

// The push constants of shaders/winograd3d_gemm.comp (also dispatched by ops/conv3d_gemm).
struct Winograd3dGemmPush {
  uint32_t k4, cc, tpad, tiles, ocv, points, block_offset;
};

// Splits V into chunks of input vec4s and M and the weights into chunks of output blocks within
// the device's bindings, from p.shape, tile, fp16_weights, points, k4 and tiles (the GEMM stage's
// part of the plan), each weight chunk at most max_weight_chunk_bytes; kUnsupported where one
// channel or block exceeds a binding.
Status split_winograd3d_gemm(const vk::DeviceLimits& limits, Winograd3dPlan& p, uint64_t max_weight_chunk_bytes);

// Transforms and packs Conv3d [O][I][3][3][3] weights for output blocks [first_block,
// first_block + block_count): `packed` holds block_count * plan.block_floats() floats
// ([block][point][C4in][4][MO] vec4; chunk i is first[i], count[i]). Zero in padded channels.
Status pack_winograd3d_weights(const Winograd3dPlan& plan, const float* weight, uint32_t first_block,
                               uint32_t block_count, std::span<float> packed);
// The same from the kernels of those blocks' output channels alone: `rows` holds Conv3d
// [O][I][3][3][3] from output channel winograd3d_block_channels(plan, first_block).first on
// (as many as the blocks cover), so that a loader reads one piece of a layer at a time.
Status pack_winograd3d_weight_rows(const Winograd3dPlan& plan, const float* rows, uint32_t first_block,
                                   uint32_t block_count, std::span<float> packed);
// The output channels [first, end) that output blocks [first_block, first_block + block_count) hold.
std::pair<uint32_t, uint32_t> winograd3d_block_channels(const Winograd3dPlan& plan, uint32_t first_block,
                                                        uint32_t block_count);
// [O] bias (null = 0) as plan.packed_bias_floats() floats.
Status pack_winograd3d_bias(const Winograd3dPlan& plan, const float* bias, std::span<float> packed);

// Records the convolution (opt: activation and residual mode; its tile and texel fields are the
// direct op's): `weights[i]` holds chunk i of plan.chunks (floats, or halves with fp16_weights).
Status record_winograd3d(vk::GraphBuilder& g, const Winograd3dPlan& plan, const Conv3dOptions& opt, vk::View input,
                         std::span<const vk::View> weights, vk::View bias, vk::View residual, vk::View output);

// The three stages alone (record_winograd3d records them with its own V and M activations):
// V holds plan.v_bytes(), M plan.m_bytes().
Status record_winograd3d_input(vk::GraphBuilder& g, const Winograd3dPlan& plan, vk::View input, vk::View v);
// `kernel_suffix` picks a variant of the plan's GEMM kernel by the suffix of its name (the
// benchmarks' probes, bench_winograd3d_probe.shaders.cmake); empty: the kernel itself.
Status record_winograd3d_gemm(vk::GraphBuilder& g, const Winograd3dPlan& plan, vk::View v,
                              std::span<const vk::View> weights, vk::View m, std::string_view kernel_suffix = {});
Status record_winograd3d_output(vk::GraphBuilder& g, const Winograd3dPlan& plan, const Conv3dOptions& opt, vk::View m,
                                vk::View bias, vk::View residual, vk::View output);

// Scalar reference of the algorithm on unpadded [C][X][Y][Z] floats from all packed blocks (as
// the device reads them: pass halves widened back to floats for fp16 storage), in double.
void winograd3d_reference(const Winograd3dPlan& plan, const Conv3dOptions& opt, const float* input,
                          std::span<const float> packed_weights, std::span<const float> packed_bias,
                          const float* residual, float* output);

}  // namespace ep::ops
