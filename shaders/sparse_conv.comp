#version 450
// Sparse convolution over a kernel map (MinkowskiEngine semantics), output-stationary:
//   out[o] = act(bias + sum_k W[k]^T in[nbr[o][k]] (+ residual[o])),  missing neighbours skipped.
// Covers submanifold (stride 1) and strided convolutions, the 1x1 downsample (K = 1) and
// anything else expressed as a kernel map. Every output row gets the bias, with or without
// neighbours (folded batch norm).
//
// An invocation computes RX rows for OCV output vec4s; all invocations of a workgroup share the
// output block (gl_WorkGroupID.z), and with SHARED_WEIGHTS each subgroup lane loads a share of
// the weights that shuffles hand to every lane (see conv2d.comp). A tap is skipped only when no
// lane of the subgroup has that neighbour, so shuffles stay in uniform control flow.
//   in [rows_in][C4in] vec4   nbr [rows_out][K]   weights [blocks][K][C4in][OCV][4] vec4
//   bias [blocks * OCV] vec4  residual/out [rows_out][C4out] vec4
// With TEXEL the input rows and the weights are read through texel buffers (texelFetch of vec4
// texels), which lavapipe gathers with vector loads (see conv2d.comp).
#extension GL_GOOGLE_include_directive : require
#include "activation.glsl"
#ifndef RX
#define RX 2
#endif
#ifndef OCV
#define OCV 2
#endif
#ifndef SHARED_WEIGHTS
#define SHARED_WEIGHTS 1
#endif
#ifndef TEXEL
#define TEXEL 0
#endif
#if SHARED_WEIGHTS
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_shuffle : require
#extension GL_KHR_shader_subgroup_vote : require
#endif

layout(local_size_x = 64) in;
layout(constant_id = 0) const uint K = 27;
layout(constant_id = 1) const uint ACT = 0;
layout(constant_id = 2) const uint RESIDUAL = 0;
layout(constant_id = 3) const uint SG = 8;
layout(constant_id = 4) const uint IDENTITY = 0;  // 1: a 1x1 conv on the same rows, no kernel map

#if TEXEL
layout(binding = 0) uniform samplerBuffer x_texels;
layout(binding = 2) uniform samplerBuffer w_texels;
#define LOAD_X(i) texelFetch(x_texels, int(i))
#define LOAD_W(i) texelFetch(w_texels, int(i))
#else
layout(std430, binding = 0) readonly buffer Input { vec4 x[]; };
layout(std430, binding = 2) readonly buffer Weights { vec4 w[]; };
#define LOAD_X(i) x[i]
#define LOAD_W(i) w[i]
#endif
layout(std430, binding = 1) readonly buffer Nbr { uint nbr[]; };
layout(std430, binding = 3) readonly buffer Bias { vec4 bias[]; };
layout(std430, binding = 4) readonly buffer Residual { vec4 res[]; };
layout(std430, binding = 5) writeonly buffer Output { vec4 y[]; };
layout(std430, binding = 6) readonly buffer Counts { uint counts[]; };

layout(push_constant) uniform Push {
  uint c4in, c4out;
  uint out_count;     // counts[] slot with the number of output rows
  uint out_capacity;
  uint block_offset;  // first output block of this dispatch (weights split over bindings)
} p;

const uint kNone = 0xFFFFFFFFu;

void main() {
  const uint tile = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  const uint rows = min(counts[p.out_count], p.out_capacity);
  const uint block = gl_WorkGroupID.z;
  const uint r0 = tile * RX;
#if SHARED_WEIGHTS
  const uint lane = gl_SubgroupInvocationID;
#else
  if (r0 >= rows) return;
#endif

  vec4 acc[RX][OCV];
  for (uint i = 0; i < RX; ++i)
    for (uint j = 0; j < OCV; ++j) acc[i][j] = vec4(0.0);

  for (uint k = 0; k < K; ++k) {
    uint src[RX];
    bool any_valid = false;
    for (uint i = 0; i < RX; ++i) {
      src[i] = r0 + i < rows ? (IDENTITY != 0 ? r0 + i : nbr[(r0 + i) * K + k]) : kNone;
      any_valid = any_valid || src[i] != kNone;
    }
#if SHARED_WEIGHTS
    if (!subgroupAny(any_valid)) continue;
#else
    if (!any_valid) continue;
#endif
    const uint w_base_k = (block * K + k) * p.c4in * OCV * 4;
    for (uint c = 0; c < p.c4in; ++c) {
      vec4 v[RX];
      for (uint i = 0; i < RX; ++i) v[i] = src[i] != kNone ? LOAD_X(src[i] * p.c4in + c) : vec4(0.0);
      const uint w_base = w_base_k + c * OCV * 4;
#if SHARED_WEIGHTS
      const uint WCOUNT = OCV * 4;
      vec4 mine[(OCV * 4 + SG - 1) / SG];
      for (uint r = 0; r < (WCOUNT + SG - 1) / SG; ++r) {
        const uint idx = r * SG + lane;
        mine[r] = idx < WCOUNT ? LOAD_W(w_base + idx) : vec4(0.0);
      }
#endif
      for (uint j = 0; j < OCV; ++j) {
        const uint q = j * 4;
#if SHARED_WEIGHTS
        const vec4 w0 = subgroupShuffle(mine[q / SG], q % SG);
        const vec4 w1 = subgroupShuffle(mine[(q + 1) / SG], (q + 1) % SG);
        const vec4 w2 = subgroupShuffle(mine[(q + 2) / SG], (q + 2) % SG);
        const vec4 w3 = subgroupShuffle(mine[(q + 3) / SG], (q + 3) % SG);
#else
        const vec4 w0 = LOAD_W(w_base + q), w1 = LOAD_W(w_base + q + 1), w2 = LOAD_W(w_base + q + 2),
                   w3 = LOAD_W(w_base + q + 3);
#endif
        for (uint i = 0; i < RX; ++i) acc[i][j] += w0 * v[i].x + w1 * v[i].y + w2 * v[i].z + w3 * v[i].w;
      }
    }
  }

  for (uint j = 0; j < OCV; ++j) {
    const uint oc4 = (p.block_offset + block) * OCV + j;
    if (oc4 >= p.c4out) break;
    const vec4 b = bias[oc4];
    for (uint i = 0; i < RX; ++i) {
      const uint r = r0 + i;
      if (r >= rows) break;
      vec4 v = acc[i][j] + b;
      if (RESIDUAL != 0) v += res[r * p.c4out + oc4];
      y[r * p.c4out + oc4] = ep_activate4(v, ACT);
    }
  }
}
