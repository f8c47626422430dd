#version 450
// Dense 3D convolution on the C4 volume layout, batch norm folded into weights and bias,
// optional residual add (before or after the activation) and activation.
//
// The 3D analogue of conv2d.comp (same work split, tuned for lavapipe): an invocation computes
// PZ adjacent output z values of one (x, y) column for OCV vec4 blocks of output channels; the
// workgroup's invocations share the output block (gl_WorkGroupID.y), so with SHARED_WEIGHTS each
// subgroup lane loads a share of the weights and subgroup shuffles hand them to every lane. A
// column of input z values is loaded once per (cin4, kx, ky) and reused across the kz taps and
// the PZ outputs.
//
//   input  [C4in][X][Y][Z] vec4            weights [OCB][C4in][K][K][K][OCV][4] vec4 (halves: uvec2)
//   bias   [OCB * OCV] vec4                output / residual [C4out][Xo][Yo][Zo] vec4
// where OCB = ceil(C4out / OCV); padded weight blocks are zero. One dispatch per weight chunk
// (whole output blocks), block_offset its first block. With TEXEL the input and the weights are
// read through texel buffers (texelFetch of vec4 texels; halves as uvec4 texels of 8), which
// lavapipe gathers with vector loads.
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
#ifndef TEXEL
#define TEXEL 0
#endif

layout(local_size_x = 64) in;
layout(constant_id = 0) const uint K = 3;
layout(constant_id = 1) const uint STRIDE = 1;
layout(constant_id = 2) const uint ACT = 0;
layout(constant_id = 3) const uint RESIDUAL = 0;  // 0 none, 1 before the activation, 2 after
layout(constant_id = 4) const uint SG = 8;        // subgroup size (SHARED_WEIGHTS variants)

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
layout(std430, binding = 1) readonly buffer Weights { uvec2 wh[]; };  // 4 halves per vec4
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
  uint c4out, xo, yo, zo;
  uint pad;
  uint tiles_z;       // ceil(zo / PZ)
  uint block_offset;  // first output block of this dispatch
} p;

const uint SPAN = (PZ - 1) * STRIDE + K;  // input z values one tile touches

void main() {
  const uint t_raw = gl_GlobalInvocationID.x;
  const bool in_range = t_raw < p.xo * p.yo * p.tiles_z;
  const uint t = in_range ? t_raw : 0;
#if SHARED_WEIGHTS
  const uint lane = gl_SubgroupInvocationID;
#endif
  const uint block = gl_WorkGroupID.y;  // uniform: index into this dispatch's weights
  const uint tz = t % p.tiles_z;
  const uint oy = (t / p.tiles_z) % p.yo;
  const uint ox = t / (p.tiles_z * p.yo);
  const uint oz0 = tz * PZ;
  const int iz0 = int(oz0 * STRIDE) - int(p.pad);

  vec4 acc[PZ][OCV];
  [[unroll]] for (uint i = 0; i < PZ; ++i)
    [[unroll]] for (uint j = 0; j < OCV; ++j) acc[i][j] = vec4(0.0);

  const uint volume = p.xi * p.yi * p.zi;
  for (uint c = 0; c < p.c4in; ++c) {
    const uint in_c = c * volume;
    for (uint kx = 0; kx < K; ++kx) {
      const int ix = int(ox * STRIDE + kx) - int(p.pad);
      for (uint ky = 0; ky < K; ++ky) {
        const int iy = int(oy * STRIDE + ky) - int(p.pad);
        const bool col_ok = ix >= 0 && ix < int(p.xi) && iy >= 0 && iy < int(p.yi);
        const uint col = in_c + (col_ok ? (uint(ix) * p.yi + uint(iy)) * p.zi : 0u);
        vec4 row[SPAN];
        [[unroll]] for (uint s = 0; s < SPAN; ++s) {
          const int iz = iz0 + int(s);
          row[s] = (col_ok && iz >= 0 && iz < int(p.zi)) ? LOAD_X(col + uint(iz)) : vec4(0.0);
        }
        const uint w_base = ((((block * p.c4in + c) * K + kx) * K + ky) * K) * OCV * 4;
#if SHARED_WEIGHTS && TEXEL && FP16_W
        // A texel holds two weight vec4s: lane l of round r has weights 2 (r SG + l) and + 1.
        const uint WTEXELS = K * OCV * 2;
        vec4 mine[2 * ((K * OCV * 2 + SG - 1) / SG)];
        [[unroll]] for (uint r = 0; r < (WTEXELS + SG - 1) / SG; ++r) {
          const uint idx = r * SG + lane;
          const uvec4 h = idx < WTEXELS ? texelFetch(w_texels, int(w_base / 2 + idx)) : uvec4(0);
          mine[2 * r] = vec4(unpackHalf2x16(h.x), unpackHalf2x16(h.y));
          mine[2 * r + 1] = vec4(unpackHalf2x16(h.z), unpackHalf2x16(h.w));
        }
#define WEIGHT(k) subgroupShuffle(mine[2 * (((k) / 2) / SG) + (k) % 2], ((k) / 2) % SG)
#elif SHARED_WEIGHTS
        const uint WCOUNT = K * OCV * 4;
        vec4 mine[(K * OCV * 4 + SG - 1) / SG];
        [[unroll]] for (uint r = 0; r < (WCOUNT + SG - 1) / SG; ++r) {
          const uint idx = r * SG + lane;
          mine[r] = idx < WCOUNT ? w_at(w_base + idx) : vec4(0.0);
        }
#define WEIGHT(k) subgroupShuffle(mine[(k) / SG], (k) % SG)
#endif
        [[unroll]] for (uint kz = 0; kz < K; ++kz) {
          [[unroll]] for (uint j = 0; j < OCV; ++j) {
            const uint k = (kz * OCV + j) * 4;
#if SHARED_WEIGHTS
            const vec4 w0 = WEIGHT(k), w1 = WEIGHT(k + 1), w2 = WEIGHT(k + 2), w3 = WEIGHT(k + 3);
#else
            const vec4 w0 = w_at(w_base + k), w1 = w_at(w_base + k + 1), w2 = w_at(w_base + k + 2), w3 = w_at(w_base + k + 3);
#endif
            [[unroll]] for (uint i = 0; i < PZ; ++i) {
              const vec4 v = row[i * STRIDE + kz];
              acc[i][j] += w0 * v.x + w1 * v.y + w2 * v.z + w3 * v.w;
            }
          }
        }
      }
    }
  }

  if (!in_range) return;
  [[unroll]] for (uint j = 0; j < OCV; ++j) {
    const uint oc4 = (p.block_offset + block) * OCV + j;
    if (oc4 >= p.c4out) break;
    const vec4 b = bias[oc4];
    const uint out_base = ((oc4 * p.xo + ox) * p.yo + oy) * p.zo;
    [[unroll]] for (uint i = 0; i < PZ; ++i) {
      const uint oz = oz0 + i;
      if (oz >= p.zo) break;
      vec4 v = acc[i][j] + b;
      if (RESIDUAL == 1) v += res[out_base + oz];
      v = ep_activate4(v, ACT);
      if (RESIDUAL == 2) v += res[out_base + oz];
      y[out_base + oz] = v;
    }
  }
}
