#version 450
// Winograd F(2x2x2, 3x3x3) output transform (ops/winograd3d): the 64 products of a tile become
// its 2x2x2 outputs Y = A^T M A along each axis, then bias, the residual (before or after the
// activation) and the activation, as ops/conv3d.
//
//   M       [OCHUNKS][64][OCC][TPAD] vec4 (texels): output chunks of OCC vec4s (one GEMM
//           dispatch each); output vec4 o is in chunk o / OCC
//   bias    [C4out] vec4      output / residual [C4out][X][Y][Z] vec4
// Invocation = (output vec4, tile), tiles fastest.
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "activation.glsl"

layout(local_size_x = 64) in;
layout(constant_id = 0) const uint ACT = 0;
layout(constant_id = 1) const uint RESIDUAL = 0;  // 0 none, 1 before the activation, 2 after

layout(binding = 0) uniform samplerBuffer m_texels;
layout(std430, binding = 1) readonly buffer Bias { vec4 bias[]; };
layout(std430, binding = 2) readonly buffer Residual { vec4 res[]; };
layout(std430, binding = 3) writeonly buffer Output { vec4 y[]; };

layout(push_constant) uniform Push {
  uint xo, yo, zo;
  uint tx, ty, tz;
  uint tpad;
  uint c4out;
  uint occ;  // output vec4s per chunk of M
} p;

// A^T of F(2, 3) on one axis: 4 products -> 2 outputs (in m0, m1).
void at(inout vec4 m0, inout vec4 m1, vec4 m2, vec4 m3) {
  const vec4 a = m0 + m1 + m2, b = m1 - m2 - m3;
  m0 = a;
  m1 = b;
}

void main() {
  const uint tiles = p.tx * p.ty * p.tz;
  const uint id = gl_GlobalInvocationID.x;
  if (id >= tiles * p.c4out) return;
  const uint t = id % tiles, oc4 = id / tiles;
  const uint tz = t % p.tz, ty = (t / p.tz) % p.ty, tx = t / (p.tz * p.ty);
  const uint chunk_base = (oc4 / p.occ) * 64 * p.occ * p.tpad + (oc4 % p.occ) * p.tpad + t;

  vec4 m[4][4][4];
  [[unroll]] for (uint a = 0; a < 4; ++a)
    [[unroll]] for (uint b = 0; b < 4; ++b)
      [[unroll]] for (uint c = 0; c < 4; ++c)
        m[a][b][c] = texelFetch(m_texels, int(chunk_base + ((a * 4 + b) * 4 + c) * p.occ * p.tpad));
  [[unroll]] for (uint a = 0; a < 4; ++a)
    [[unroll]] for (uint b = 0; b < 4; ++b) at(m[a][b][0], m[a][b][1], m[a][b][2], m[a][b][3]);  // along z
  [[unroll]] for (uint a = 0; a < 4; ++a)
    [[unroll]] for (uint c = 0; c < 2; ++c) at(m[a][0][c], m[a][1][c], m[a][2][c], m[a][3][c]);  // along y
  [[unroll]] for (uint b = 0; b < 2; ++b)
    [[unroll]] for (uint c = 0; c < 2; ++c) at(m[0][b][c], m[1][b][c], m[2][b][c], m[3][b][c]);  // along x

  const vec4 bv = bias[oc4];
  [[unroll]] for (uint a = 0; a < 2; ++a) {
    const uint ox = 2 * tx + a;
    [[unroll]] for (uint b = 0; b < 2; ++b) {
      const uint oy = 2 * ty + b;
      [[unroll]] for (uint c = 0; c < 2; ++c) {
        const uint oz = 2 * tz + c;
        if (ox >= p.xo || oy >= p.yo || oz >= p.zo) continue;
        const uint o = ((oc4 * p.xo + ox) * p.yo + oy) * p.zo + oz;
        vec4 v = m[a][b][c] + bv;
        if (RESIDUAL == 1) v += res[o];
        v = ep_activate4(v, ACT);
        if (RESIDUAL == 2) v += res[o];
        y[o] = v;
      }
    }
  }
}
