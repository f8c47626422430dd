#version 450
// The gather-GEMM-scatter form of ops/sparse_conv (MinkowskiEngine semantics, as sparse_conv.comp):
//   out[o] = act(bias + sum_k W[k]^T in[nbr[o][k]] (+ residual[o])),
// one GEMM per kernel offset over the rows that have that neighbour only, where the fused kernel
// walks every offset for every row of a subgroup (present or not). Passes (PASS):
//   1 LISTS: one invocation per output row appends the row to the list of each offset it has a
//            neighbour at (atomic counters; the order inside a list does not change any sum);
//   2 INIT:  out = bias (+ residual), one invocation per output row;
//   3 ACCUM: for offset p.tap, out[o] += W[tap]^T in[nbr[o][tap]] over the offset's list: RX rows
//            x OCV output vec4s per invocation, weights shared across the subgroup by shuffles
//            and read (like the input rows) through texel buffers with TEXEL;
//   4 ACT:   out = act(out) (recorded only when the activation is not the identity).
// Offsets run one after another (barriers between the dispatches), so each output row gets its
// offsets' products added in offset order, as the fused kernel adds them.
//   in [rows_in][C4in] vec4   nbr [capacity][K] uint   lists [K][capacity] uint   counts[K]
//   weights [blocks][K][C4in][OCV][4] vec4 (the fused kernel's packing)   out [rows][C4out] vec4
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "activation.glsl"
#ifndef PASS
#define PASS 3
#endif
#ifndef RX
#define RX 4
#endif
#ifndef OCV
#define OCV 8
#endif
#ifndef TEXEL
#define TEXEL 1
#endif
// Bench-only probes of ACCUM (bench_sparse_gemm_probe.shaders.cmake; their sums are no
// convolution): PROBE 1 reads the rows and weights once and only perturbs them per input vec4
// (shuffles and multiplies without the texel reads); PROBE 2 also drops the shuffles.
#ifndef PROBE
#define PROBE 0
#endif
#if PASS == 3
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_shuffle : require
#endif

layout(local_size_x = 64) in;
layout(constant_id = 0) const uint K = 27;
layout(constant_id = 1) const uint ACT = 0;
layout(constant_id = 2) const uint RESIDUAL = 0;
layout(constant_id = 3) const uint SG = 8;

#if TEXEL && PASS == 3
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
layout(std430, binding = 2) readonly buffer Bias { vec4 bias[]; };  // INIT: bias; else unused
layout(std430, binding = 3) readonly buffer Residual { vec4 res[]; };
layout(std430, binding = 4) buffer Output { vec4 y[]; };
layout(std430, binding = 5) readonly buffer Nbr { uint nbr[]; };
layout(std430, binding = 6) buffer Lists { uint lists[]; };
layout(std430, binding = 7) buffer ListCounts { uint list_counts[]; };
layout(std430, binding = 8) readonly buffer Counts { uint counts[]; };

layout(push_constant) uniform Push {
  uint c4in, c4out;
  uint out_count;     // counts[] slot with the number of output rows
  uint out_capacity;
  uint block_offset;  // first output block of this dispatch (weights split over bindings)
  uint tap;           // ACCUM: the kernel offset
} p;

const uint kNone = 0xFFFFFFFFu;

uint item() { return gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x; }

void main() {
  const uint rows = min(counts[p.out_count], p.out_capacity);
#if PASS == 1
  const uint o = item();
  if (o >= rows) return;
  for (uint k = 0; k < K; ++k) {
    if (nbr[o * K + k] != kNone) lists[k * p.out_capacity + atomicAdd(list_counts[k], 1u)] = o;
  }
#elif PASS == 2 || PASS == 4
  const uint o = item();
  if (o >= rows) return;
  for (uint c = 0; c < p.c4out; ++c) {
    const uint i = o * p.c4out + c;
#if PASS == 2
    vec4 v = bias[c];
    if (RESIDUAL != 0) v += res[i];
    y[i] = v;
#else
    y[i] = ep_activate4(y[i], ACT);
#endif
  }
#else
  const uint count = min(list_counts[p.tap], p.out_capacity);
  const uint r0 = item() * RX;
  const uint block = gl_WorkGroupID.z;
  const uint lane = gl_SubgroupInvocationID;
  // No early return: the shuffles need every lane. Rows past the list's end gather nothing.
  uint dst[RX], src[RX];
  [[unroll]] for (uint i = 0; i < RX; ++i) {
    dst[i] = r0 + i < count ? lists[p.tap * p.out_capacity + r0 + i] : kNone;
    src[i] = dst[i] != kNone ? nbr[dst[i] * K + p.tap] : kNone;
  }
  vec4 acc[RX][OCV];
  [[unroll]] for (uint i = 0; i < RX; ++i) {
    [[unroll]] for (uint j = 0; j < OCV; ++j) acc[i][j] = vec4(0.0);
  }
  const uint w_base_k = (block * K + p.tap) * p.c4in * OCV * 4;
  const uint NW = (OCV * 4 + SG - 1) / SG;
#if PROBE
  vec4 v0[RX], mine0[NW];
  [[unroll]] for (uint i = 0; i < RX; ++i) v0[i] = src[i] != kNone ? LOAD_X(src[i] * p.c4in) : vec4(0.0);
  [[unroll]] for (uint r = 0; r < NW; ++r) mine0[r] = LOAD_W(w_base_k + r * SG + lane);
#endif
  for (uint c = 0; c < p.c4in; ++c) {
    vec4 v[RX];
    vec4 mine[NW];
#if PROBE
    [[unroll]] for (uint i = 0; i < RX; ++i) v[i] = v0[i] + float(c);
    [[unroll]] for (uint r = 0; r < NW; ++r) mine[r] = mine0[r] + float(c);
#else
    [[unroll]] for (uint i = 0; i < RX; ++i) v[i] = src[i] != kNone ? LOAD_X(src[i] * p.c4in + c) : vec4(0.0);
    [[unroll]] for (uint r = 0; r < NW; ++r) {
      const uint idx = r * SG + lane;
      mine[r] = idx < OCV * 4 ? LOAD_W(w_base_k + c * OCV * 4 + idx) : vec4(0.0);
    }
#endif
    [[unroll]] for (uint j = 0; j < OCV; ++j) {
      const uint q = j * 4;
#if PROBE == 2
      const vec4 w0 = mine[q / SG], w1 = mine[(q + 1) / SG], w2 = mine[(q + 2) / SG], w3 = mine[(q + 3) / SG];
#else
      const vec4 w0 = subgroupShuffle(mine[q / SG], q % SG);
      const vec4 w1 = subgroupShuffle(mine[(q + 1) / SG], (q + 1) % SG);
      const vec4 w2 = subgroupShuffle(mine[(q + 2) / SG], (q + 2) % SG);
      const vec4 w3 = subgroupShuffle(mine[(q + 3) / SG], (q + 3) % SG);
#endif
      [[unroll]] for (uint i = 0; i < RX; ++i) acc[i][j] += w0 * v[i].x + w1 * v[i].y + w2 * v[i].z + w3 * v[i].w;
    }
  }
  [[unroll]] for (uint j = 0; j < OCV; ++j) {
    const uint oc4 = (p.block_offset + block) * OCV + j;
    if (oc4 >= p.c4out) break;
    [[unroll]] for (uint i = 0; i < RX; ++i) {
      if (dst[i] == kNone) break;
      y[dst[i] * p.c4out + oc4] += acc[i][j];
    }
  }
#endif
}
