#version 450
// ConvTranspose3d, kernel 2, stride 2, no padding, on the C4 volume layout, batch norm folded:
//   out[:, 2i+a, 2j+b, 2k+c] = act(bias + sum_cin in[cin, i, j, k] W[cin, :, a, b, c])
// Every output cell has exactly one input cell and one tap (its parity), so the tap is a
// dispatch dimension (gl_WorkGroupID.z = 4a + 2b + c) and an invocation computes PZ adjacent
// input z values of one (i, j) column for OCV output vec4s of one block (gl_WorkGroupID.y),
// weights shared across the subgroup as in conv3d.comp; with TEXEL the input and the weights are
// read through texel buffers.
//
//   input  [C4in][X][Y][Z] vec4            weights [OCB][8][C4in][OCV][4] vec4 (halves: uvec2)
//   bias   [OCB * OCV] vec4                output [C4out][2X][2Y][2Z] vec4
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "activation.glsl"
#ifndef SHARED_WEIGHTS
#define SHARED_WEIGHTS 1
#endif
#if SHARED_WEIGHTS
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_shuffle : require
#endif
#ifndef PZ
#define PZ 4
#endif
#ifndef OCV
#define OCV 2
#endif
#ifndef FP16_W
#define FP16_W 0
#endif

layout(local_size_x = 64) in;
layout(constant_id = 0) const uint ACT = 0;
layout(constant_id = 1) const uint RESIDUAL = 0;  // 0 none, 1 before the activation, 2 after
layout(constant_id = 2) const uint SG = 8;

#ifndef TEXEL
#define TEXEL 0
#endif
#if TEXEL
layout(binding = 0) uniform samplerBuffer x_texels;
#define LOAD_X(i) texelFetch(x_texels, int(i))
#if FP16_W
layout(binding = 1) uniform usamplerBuffer w_texels;  // 8 halves (two weight vec4s) per texel
vec4 w_at(uint i) {
  const uvec4 h = texelFetch(w_texels, int(i / 2));
  return (i & 1u) == 0u ? vec4(unpackHalf2x16(h.x), unpackHalf2x16(h.y)) : vec4(unpackHalf2x16(h.z), unpackHalf2x16(h.w));
}
#else
layout(binding = 1) uniform samplerBuffer w_texels;
vec4 w_at(uint i) { return texelFetch(w_texels, int(i)); }
#endif
#else
layout(std430, binding = 0) readonly buffer Input { vec4 x[]; };
#define LOAD_X(i) x[i]
#if FP16_W
layout(std430, binding = 1) readonly buffer Weights { uvec2 wh[]; };
vec4 w_at(uint i) { const uvec2 h = wh[i]; return vec4(unpackHalf2x16(h.x), unpackHalf2x16(h.y)); }
#else
layout(std430, binding = 1) readonly buffer Weights { vec4 w[]; };
vec4 w_at(uint i) { return w[i]; }
#endif
#endif
layout(std430, binding = 2) readonly buffer Bias { vec4 bias[]; };
layout(std430, binding = 3) readonly buffer Residual { vec4 res[]; };
layout(std430, binding = 4) writeonly buffer Output { vec4 y[]; };

layout(push_constant) uniform Push {
  uint c4in, xi, yi, zi;
  uint c4out;
  uint tiles_z;       // ceil(zi / PZ)
  uint block_offset;
} p;

void main() {
  const uint t_raw = gl_GlobalInvocationID.x;
  const bool in_range = t_raw < p.xi * p.yi * p.tiles_z;
  const uint t = in_range ? t_raw : 0;
#if SHARED_WEIGHTS
  const uint lane = gl_SubgroupInvocationID;
#endif
  const uint block = gl_WorkGroupID.y;
  const uint tap = gl_WorkGroupID.z;
  const uint tz = t % p.tiles_z;
  const uint iy = (t / p.tiles_z) % p.yi;
  const uint ix = t / (p.tiles_z * p.yi);
  const uint iz0 = tz * PZ;

  vec4 acc[PZ][OCV];
  [[unroll]] for (uint i = 0; i < PZ; ++i)
    [[unroll]] for (uint j = 0; j < OCV; ++j) acc[i][j] = vec4(0.0);

  const uint volume = p.xi * p.yi * p.zi;
  const uint col = (ix * p.yi + iy) * p.zi;
  for (uint c = 0; c < p.c4in; ++c) {
    vec4 v[PZ];
    [[unroll]] for (uint i = 0; i < PZ; ++i) v[i] = iz0 + i < p.zi ? LOAD_X(c * volume + col + iz0 + i) : vec4(0.0);
    const uint w_base = ((block * 8 + tap) * p.c4in + c) * OCV * 4;
#if SHARED_WEIGHTS && TEXEL && FP16_W
    // A texel holds two weight vec4s: lane l of round r has weights 2 (r SG + l) and + 1.
    const uint WTEXELS = OCV * 2;
    vec4 mine[2 * ((OCV * 2 + SG - 1) / SG)];
    [[unroll]] for (uint r = 0; r < (WTEXELS + SG - 1) / SG; ++r) {
      const uint idx = r * SG + lane;
      const uvec4 h = idx < WTEXELS ? texelFetch(w_texels, int(w_base / 2 + idx)) : uvec4(0);
      mine[2 * r] = vec4(unpackHalf2x16(h.x), unpackHalf2x16(h.y));
      mine[2 * r + 1] = vec4(unpackHalf2x16(h.z), unpackHalf2x16(h.w));
    }
#define WEIGHT(k) subgroupShuffle(mine[2 * (((k) / 2) / SG) + (k) % 2], ((k) / 2) % SG)
#elif SHARED_WEIGHTS
    const uint WCOUNT = OCV * 4;
    vec4 mine[(OCV * 4 + SG - 1) / SG];
    [[unroll]] for (uint r = 0; r < (WCOUNT + SG - 1) / SG; ++r) {
      const uint idx = r * SG + lane;
      mine[r] = idx < WCOUNT ? w_at(w_base + idx) : vec4(0.0);
    }
#define WEIGHT(k) subgroupShuffle(mine[(k) / SG], (k) % SG)
#endif
    [[unroll]] for (uint j = 0; j < OCV; ++j) {
      const uint k = j * 4;
#if SHARED_WEIGHTS
      const vec4 w0 = WEIGHT(k), w1 = WEIGHT(k + 1), w2 = WEIGHT(k + 2), w3 = WEIGHT(k + 3);
#else
      const vec4 w0 = w_at(w_base + k), w1 = w_at(w_base + k + 1), w2 = w_at(w_base + k + 2), w3 = w_at(w_base + k + 3);
#endif
      [[unroll]] for (uint i = 0; i < PZ; ++i) acc[i][j] += w0 * v[i].x + w1 * v[i].y + w2 * v[i].z + w3 * v[i].w;
    }
  }

  if (!in_range) return;
  const uint a = tap >> 2, b = (tap >> 1) & 1u, cz = tap & 1u;
  const uint xo = 2 * p.xi, yo = 2 * p.yi, zo = 2 * p.zi;
  [[unroll]] for (uint j = 0; j < OCV; ++j) {
    const uint oc4 = (p.block_offset + block) * OCV + j;
    if (oc4 >= p.c4out) break;
    const vec4 bv = bias[oc4];
    const uint out_base = ((oc4 * xo + 2 * ix + a) * yo + 2 * iy + b) * zo + cz;
    [[unroll]] for (uint i = 0; i < PZ; ++i) {
      if (iz0 + i >= p.zi) break;
      const uint o = out_base + 2 * (iz0 + i);
      vec4 r = acc[i][j] + bv;
      if (RESIDUAL == 1) r += res[o];
      r = ep_activate4(r, ACT);
      if (RESIDUAL == 2) r += res[o];
      y[o] = r;
    }
  }
}
