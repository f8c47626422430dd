#version 450
// The transforms of a Winograd F(MxM, 3x3) convolution (ops/conv2d, stride 1), on the C4 layout.
// The convolution is  Y = A^T [ U (.) V ] A  per tile of MxM outputs, with U = G g G^T the
// transformed weights (packed on the host at load) and V = B^T d B the transformed input patch
// d of (M + 2) x (M + 2) pixels; the element-wise products summed over input channels are
// ALPHA^2 = (M + 2)^2 independent GEMMs, recorded between the two passes of this shader with
// the 1x1 convolution's kernel (a batch of ALPHA^2 weight sets).
//
// INPUT_TRANSFORM: one invocation per (tile, input vec4 channel, image): reads the patch (zero
// outside the image and the padding), writes V[xi][c4][row] (row = image * tiles + tile).
// OUTPUT_TRANSFORM: one invocation per (tile, output vec4 channel, image): reads M[xi][oc4][row],
// writes the MxM outputs of the tile inside the image with bias, residual and activation.
//
// M = 4: B^T, G, A^T of Lavin & Gray (points 0, +-1, +-2, inf); M = 2: points 0, +-1, inf.
// With TEXEL the reads go through a texel buffer (cheaper on lavapipe, see conv2d.comp).
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "activation.glsl"

#ifndef M
#define M 4
#endif
#ifndef TEXEL
#define TEXEL 0
#endif
#define ALPHA (M + 2)

layout(local_size_x = 64) in;
layout(constant_id = 0) const uint ACT = 0;
layout(constant_id = 1) const uint RESIDUAL = 0;

#if TEXEL
layout(binding = 0) uniform samplerBuffer x_texels;
#define LOAD_X(i) texelFetch(x_texels, int(i))
#else
layout(std430, binding = 0) readonly buffer Input { vec4 x[]; };
#define LOAD_X(i) x[i]
#endif
layout(std430, binding = 1) readonly buffer Bias { vec4 bias[]; };
layout(std430, binding = 2) readonly buffer Residual { vec4 res[]; };
layout(std430, binding = 3) writeonly buffer Output { vec4 y[]; };

layout(push_constant) uniform Push {
  uint c4;            // vec4 channels of the tensor this pass reads
  uint h, w;          // input: image size; output: output size
  uint tiles_x, tiles;  // tiles per row, per image
  uint rows;          // images * tiles: the GEMM's row count
  uint pad_y, pad_x;  // input transform only
} p;

#if M == 4
// Rows of B^T (6 x 6) and A^T (4 x 6), written out so that every product is a constant.
vec4[6] bt_mul(vec4 d[6]) {
  vec4 r[6];
  r[0] = 4.0 * d[0] - 5.0 * d[2] + d[4];
  r[1] = -4.0 * d[1] - 4.0 * d[2] + d[3] + d[4];
  r[2] = 4.0 * d[1] - 4.0 * d[2] - d[3] + d[4];
  r[3] = -2.0 * d[1] - d[2] + 2.0 * d[3] + d[4];
  r[4] = 2.0 * d[1] - d[2] - 2.0 * d[3] + d[4];
  r[5] = 4.0 * d[1] - 5.0 * d[3] + d[5];
  return r;
}
vec4[4] at_mul(vec4 m[6]) {
  vec4 r[4];
  const vec4 a = m[1] + m[2], b = m[1] - m[2], c = m[3] + m[4], e = m[3] - m[4];
  r[0] = m[0] + a + c;
  r[1] = b + 2.0 * e;
  r[2] = a + 4.0 * c;
  r[3] = b + 8.0 * e + m[5];
  return r;
}
#else
vec4[4] bt_mul(vec4 d[4]) {
  vec4 r[4];
  r[0] = d[0] - d[2];
  r[1] = d[1] + d[2];
  r[2] = d[2] - d[1];
  r[3] = d[1] - d[3];
  return r;
}
vec4[2] at_mul(vec4 m[4]) {
  vec4 r[2];
  r[0] = m[0] + m[1] + m[2];
  r[1] = m[1] - m[2] - m[3];
  return r;
}
#endif

void main() {
  const uint tile = gl_GlobalInvocationID.x;
  if (tile >= p.tiles) return;
  const uint c = gl_WorkGroupID.y;
  const uint n = gl_WorkGroupID.z;
  const uint ty = tile / p.tiles_x, tx = tile % p.tiles_x;
  const uint row = n * p.tiles + tile;
#ifdef INPUT_TRANSFORM
  const int y0 = int(ty * M) - int(p.pad_y), x0 = int(tx * M) - int(p.pad_x);
  const uint base = (n * p.c4 + c) * p.h * p.w;
  vec4 t[ALPHA][ALPHA];  // t = B^T d, column by column
  [[unroll]] for (uint j = 0; j < ALPHA; ++j) {
    vec4 col[ALPHA];
    const int ix = x0 + int(j);
    const bool x_ok = ix >= 0 && ix < int(p.w);
    [[unroll]] for (uint i = 0; i < ALPHA; ++i) {
      const int iy = y0 + int(i);
      col[i] = x_ok && iy >= 0 && iy < int(p.h) ? LOAD_X(base + uint(iy) * p.w + uint(ix)) : vec4(0.0);
    }
    const vec4 r[ALPHA] = bt_mul(col);
    [[unroll]] for (uint i = 0; i < ALPHA; ++i) t[i][j] = r[i];
  }
  [[unroll]] for (uint i = 0; i < ALPHA; ++i) {
    const vec4 v[ALPHA] = bt_mul(t[i]);  // (B^T d) B: the same combination along the other axis
    [[unroll]] for (uint j = 0; j < ALPHA; ++j) y[((i * ALPHA + j) * p.c4 + c) * p.rows + row] = v[j];
  }
#else
  vec4 t[M][ALPHA];  // t = A^T m, column by column
  [[unroll]] for (uint j = 0; j < ALPHA; ++j) {
    vec4 col[ALPHA];
    [[unroll]] for (uint i = 0; i < ALPHA; ++i) col[i] = LOAD_X(((i * ALPHA + j) * p.c4 + c) * p.rows + row);
    const vec4 r[M] = at_mul(col);
    [[unroll]] for (uint i = 0; i < M; ++i) t[i][j] = r[i];
  }
  const vec4 b = bias[c];
  const uint out_base = (n * p.c4 + c) * p.h * p.w;
  [[unroll]] for (uint i = 0; i < M; ++i) {
    const vec4 o[M] = at_mul(t[i]);
    const uint oy = ty * M + i;
    [[unroll]] for (uint j = 0; j < M; ++j) {
      const uint ox = tx * M + j;
      if (oy < p.h && ox < p.w) {
        const uint at = out_base + oy * p.w + ox;
        vec4 v = o[j] + b;
        if (RESIDUAL != 0) v += res[at];
        y[at] = ep_activate4(v, ACT);
      }
    }
  }
#endif
}
