#version 450
// MinkowskiGenerativeConvolutionTranspose, kernel 2 stride 2: every input row p gets the 8
// children p + t_child * (i, j, k), child index k = i + 2j + 4k (x fastest), stored parent-major
// at row 8p + k, with out[8p + k] = act(bias + W[k]^T in[p]) (batch norm folded; the bias goes
// to every child). Block z = output block * 8 + child, so the weights of a workgroup are uniform.
//   in [rows][C4in]   weights [blocks][8][C4in][OCV][4] vec4   out [8 rows][C4out]
// An invocation computes RX parents x OCV output vec4s of one child. With SHARED_WEIGHTS each
// subgroup lane loads a share of the weights that shuffles hand to every lane (as in
// sparse_conv.comp), so no lane returns early; with TEXEL the input rows and the weights are
// read through texel buffers, which lavapipe gathers with vector loads.
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "activation.glsl"
#ifndef RX
#define RX 2
#endif
#ifndef OCV
#define OCV 2
#endif
#ifndef SHARED_WEIGHTS
#define SHARED_WEIGHTS 0
#endif
#ifndef TEXEL
#define TEXEL 0
#endif
#if SHARED_WEIGHTS
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_shuffle : require
#endif

layout(local_size_x = 64) in;
layout(constant_id = 0) const uint ACT = 0;
layout(constant_id = 1) const uint SG = 8;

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
layout(std430, binding = 1) readonly buffer CoordsIn { ivec4 coords_in[]; };
layout(std430, binding = 3) readonly buffer Bias { vec4 bias[]; };
layout(std430, binding = 4) writeonly buffer Output { vec4 y[]; };
layout(std430, binding = 5) writeonly buffer CoordsOut { ivec4 coords_out[]; };
layout(std430, binding = 6) buffer Counts { uint counts[]; };
layout(push_constant) uniform Push {
  uint c4in, c4out;
  uint in_count, in_capacity;
  uint out_count;     // counts[] slot set to 8 * input rows (by the finalize dispatch)
  int child_stride;   // t / 2
  uint finalize;      // 1: only write the output count
  uint out_capacity;  // output rows; children past it are dropped and counted
  uint overflow;      // counts[] slot
} p;

void main() {
  if (p.finalize != 0) {
    if (gl_GlobalInvocationID.x == 0) {
      const uint children = 8u * min(counts[p.in_count], p.in_capacity);
      counts[p.out_count] = min(children, p.out_capacity);
      counts[p.overflow] += children - min(children, p.out_capacity);
    }
    return;
  }
  const uint tile = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  const uint rows = min(counts[p.in_count], p.in_capacity);
  const uint child = gl_WorkGroupID.z % 8u, block = gl_WorkGroupID.z / 8u;
  const uint r0 = tile * RX;
#if SHARED_WEIGHTS
  const uint lane = gl_SubgroupInvocationID;
  // Whole subgroups past the last row leave together (the shuffles need only their own lanes).
  if ((tile - lane) * RX >= rows) return;
#else
  if (r0 >= rows) return;
#endif
  vec4 acc[RX][OCV];
  [[unroll]] for (uint i = 0; i < RX; ++i) {
    [[unroll]] for (uint j = 0; j < OCV; ++j) acc[i][j] = vec4(0.0);
  }
  const uint w_base_k = (block * 8u + child) * p.c4in * OCV * 4;
  for (uint c = 0; c < p.c4in; ++c) {
    vec4 v[RX];
    [[unroll]] for (uint i = 0; i < RX; ++i) v[i] = r0 + i < rows ? LOAD_X((r0 + i) * p.c4in + c) : vec4(0.0);
    const uint wb = w_base_k + c * OCV * 4;
#if SHARED_WEIGHTS
    const uint NW = (OCV * 4 + SG - 1) / SG;
    vec4 mine[NW];
    [[unroll]] for (uint r = 0; r < NW; ++r) {
      const uint idx = r * SG + lane;
      mine[r] = idx < OCV * 4 ? LOAD_W(wb + idx) : vec4(0.0);
    }
#endif
    [[unroll]] for (uint j = 0; j < OCV; ++j) {
      const uint q = j * 4;
#if SHARED_WEIGHTS
      const vec4 w0 = subgroupShuffle(mine[q / SG], q % SG);
      const vec4 w1 = subgroupShuffle(mine[(q + 1) / SG], (q + 1) % SG);
      const vec4 w2 = subgroupShuffle(mine[(q + 2) / SG], (q + 2) % SG);
      const vec4 w3 = subgroupShuffle(mine[(q + 3) / SG], (q + 3) % SG);
#else
      const vec4 w0 = LOAD_W(wb + q), w1 = LOAD_W(wb + q + 1), w2 = LOAD_W(wb + q + 2), w3 = LOAD_W(wb + q + 3);
#endif
      [[unroll]] for (uint i = 0; i < RX; ++i) acc[i][j] += w0 * v[i].x + w1 * v[i].y + w2 * v[i].z + w3 * v[i].w;
    }
  }
  const ivec3 off = ivec3(int(child & 1u), int((child >> 1) & 1u), int(child >> 2)) * p.child_stride;
  [[unroll]] for (uint i = 0; i < RX; ++i) {
    const uint r = r0 + i;
    if (r >= rows) break;
    const uint out_row = r * 8u + child;
    if (out_row >= p.out_capacity) break;
    if (block == 0) coords_out[out_row] = ivec4(coords_in[r].xyz + off, 0);
    [[unroll]] for (uint j = 0; j < OCV; ++j) {
      const uint oc4 = block * OCV + j;
      if (oc4 >= p.c4out) break;
      y[out_row * p.c4out + oc4] = ep_activate4(acc[i][j] + bias[oc4], ACT);
    }
  }
}
