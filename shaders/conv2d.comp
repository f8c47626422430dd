#version 450
// 2D convolution on the C4 layout, batch-norm folded into weights and bias, optional residual
// add and activation.
//
// Work split (tuned for lavapipe, where each invocation is one SIMD lane and per-lane buffer
// reads are gathers): an invocation computes PX adjacent output pixels of one row for OCV
// vec4 blocks of output channels. All invocations of a workgroup share the output channels
// (gl_WorkGroupID.y). Lavapipe gathers uniform reads per lane like any other, so with
// SHARED_WEIGHTS each lane of a subgroup loads a share of the weights and subgroup shuffles
// hand them to all lanes (measured: about 2x faster); SHARED_WEIGHTS=0 is the fallback for
// devices without subgroup shuffles. Inputs of a row are loaded once per (cin4, ky) and reused
// across the kx taps. With TEXEL the input and the weights are read through texel buffers
// (texelFetch of vec4 texels): lavapipe gathers a texel per lane with vector loads, where a
// storage-buffer load is a scalar loop over the lanes (measured: about 10x cheaper per vec4).
//
//   input   [N][C4in][H][W] vec4          weights [OCB][C4in][KH][KW][OCV][4] vec4
//   (or [OCB][N][C4in][KH][KW][OCV][4] with a weight set per image: the Winograd GEMM)
//   bias    [OCB * OCV] vec4              output  [N][C4out][Ho][Wo] vec4 (residual alike)
// where OCB = ceil(C4out / OCV) output blocks; padded weight blocks are zero.
#extension GL_GOOGLE_include_directive : require
#include "activation.glsl"
#ifndef SHARED_WEIGHTS
#define SHARED_WEIGHTS 1
#endif
#ifndef TEXEL
#define TEXEL 0
#endif
#if SHARED_WEIGHTS
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_shuffle : require
#endif

#ifndef PX
#define PX 4
#endif
#ifndef OCV
#define OCV 2
#endif

layout(local_size_x_id = 6) in;  // 64, or fewer lanes for small outputs
layout(constant_id = 0) const uint KH = 3;
layout(constant_id = 1) const uint KW = 3;
layout(constant_id = 2) const uint STRIDE = 1;
layout(constant_id = 3) const uint ACT = 0;
layout(constant_id = 4) const uint RESIDUAL = 0;
layout(constant_id = 5) const uint SG = 8;  // subgroup size (SHARED_WEIGHTS variants)

#if TEXEL
layout(binding = 0) uniform samplerBuffer x_texels;
layout(binding = 1) uniform samplerBuffer w_texels;
#define LOAD_X(i) texelFetch(x_texels, int(i))
#define LOAD_W(i) texelFetch(w_texels, int(i))
#else
layout(std430, binding = 0) readonly buffer Input { vec4 x[]; };
layout(std430, binding = 1) readonly buffer Weights { vec4 w[]; };
#define LOAD_X(i) x[i]
#define LOAD_W(i) w[i]
#endif
layout(std430, binding = 2) readonly buffer Bias { vec4 bias[]; };
layout(std430, binding = 3) readonly buffer Residual { vec4 res[]; };
layout(std430, binding = 4) writeonly buffer Output { vec4 y[]; };

layout(push_constant) uniform Push {
  uint c4in, h, w;
  uint c4out, ho, wo;
  uint pad_y, pad_x;
  uint tiles_x;       // ceil(wo / PX)
  uint block_offset;  // first output block of this dispatch (weights split over bindings)
  uint w_batches;     // 1: the same weights for every image; else a weight set per image
} p;

const uint SPAN = (PX - 1) * STRIDE + KW;  // input columns one row of a tile touches

void main() {
  const uint tile_raw = gl_GlobalInvocationID.x;
  const bool in_range = tile_raw < p.ho * p.tiles_x;
  const uint tile = in_range ? tile_raw : 0;
#if SHARED_WEIGHTS
  const uint lane = gl_SubgroupInvocationID;
#endif
  const uint block = gl_WorkGroupID.y;            // uniform: index into this dispatch's weights
  const uint n = gl_WorkGroupID.z;
  const uint oy = tile / p.tiles_x;
  const uint ox0 = (tile % p.tiles_x) * PX;
  const int ix0 = int(ox0 * STRIDE) - int(p.pad_x);

  vec4 acc[PX][OCV];
  for (uint i = 0; i < PX; ++i)
    for (uint j = 0; j < OCV; ++j) acc[i][j] = vec4(0.0);

  const uint plane = p.h * p.w;
  for (uint c = 0; c < p.c4in; ++c) {
    const uint in_base = (n * p.c4in + c) * plane;
    const uint w_base_c = ((block * p.w_batches + (p.w_batches == 1 ? 0 : n)) * p.c4in + c) * KH * KW * OCV * 4;
    for (uint ky = 0; ky < KH; ++ky) {
      const int iy = int(oy * STRIDE + ky) - int(p.pad_y);
      const bool row_ok = iy >= 0 && iy < int(p.h);
      vec4 row[SPAN];
      for (uint s = 0; s < SPAN; ++s) {
        const int ix = ix0 + int(s);
        row[s] = (row_ok && ix >= 0 && ix < int(p.w)) ? LOAD_X(in_base + uint(iy) * p.w + uint(ix)) : vec4(0.0);
      }
      const uint w_base = w_base_c + ky * KW * OCV * 4;
#if SHARED_WEIGHTS
      // Each lane loads a share of this row's weights; shuffles hand them to every lane.
      const uint WCOUNT = KW * OCV * 4;
      vec4 mine[(KW * OCV * 4 + SG - 1) / SG];
      for (uint r = 0; r < (WCOUNT + SG - 1) / SG; ++r) {
        const uint idx = r * SG + lane;
        mine[r] = idx < WCOUNT ? LOAD_W(w_base + idx) : vec4(0.0);
      }
#endif
      for (uint kx = 0; kx < KW; ++kx) {
        for (uint j = 0; j < OCV; ++j) {
          const uint k = (kx * OCV + j) * 4;
#if SHARED_WEIGHTS
          const vec4 w0 = subgroupShuffle(mine[k / SG], k % SG);
          const vec4 w1 = subgroupShuffle(mine[(k + 1) / SG], (k + 1) % SG);
          const vec4 w2 = subgroupShuffle(mine[(k + 2) / SG], (k + 2) % SG);
          const vec4 w3 = subgroupShuffle(mine[(k + 3) / SG], (k + 3) % SG);
#else
          const vec4 w0 = LOAD_W(w_base + k), w1 = LOAD_W(w_base + k + 1), w2 = LOAD_W(w_base + k + 2),
                     w3 = LOAD_W(w_base + k + 3);
#endif
          for (uint i = 0; i < PX; ++i) {
            const vec4 v = row[i * STRIDE + kx];
            acc[i][j] += w0 * v.x + w1 * v.y + w2 * v.z + w3 * v.w;
          }
        }
      }
    }
  }

  if (!in_range) return;
  for (uint j = 0; j < OCV; ++j) {
    const uint oc4 = (p.block_offset + block) * OCV + j;
    if (oc4 >= p.c4out) break;
    const vec4 b = bias[oc4];
    const uint out_base = ((n * p.c4out + oc4) * p.ho + oy) * p.wo;
    for (uint i = 0; i < PX; ++i) {
      const uint ox = ox0 + i;
      if (ox >= p.wo) break;
      vec4 v = acc[i][j] + b;
      if (RESIDUAL != 0) v += res[out_base + ox];
      y[out_base + ox] = ep_activate4(v, ACT);
    }
  }
}
