#version 450
// out[M][N] = act(A[M][K] * W + bias) + residual, fp32: the subgroup-shared variant of
// ops/matmul for CPU drivers (the `cpu` kernel profile).
//
// Each invocation keeps ROWS x COLS4 vec4s of out; the invocations of a workgroup share the
// column block (gl_WorkGroupID.y). Per step of 4 along K, every lane of a subgroup loads a
// share of the block's 4 x COLS4 W vec4s and subgroup shuffles hand them to all lanes (as in
// conv2d.comp): lavapipe loads even a uniform address once per lane, so this divides the W
// loads by the subgroup size. With TEXEL, A and W are read through texel buffers (a texel per
// lane is gathered with vector loads; a storage-buffer load is a scalar loop over the lanes).
// Every loop is unrolled ([[unroll]]): without it NIR keeps the register tile in indexed
// arrays, which lavapipe spills per lane (measured: 1.5x slower, docs/lavapipe-performance.md).
//   W_KN 1: W is [K][N] (vec4 = 4 columns of one row); 0: [N][K] (vec4 = 4 K of one column,
//   transposed after the shuffle).
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_shuffle : require
#include "activation.glsl"

#ifndef ROWS
#define ROWS 4
#endif
#ifndef COLS4
#define COLS4 4
#endif
#ifndef TEXEL
#define TEXEL 1
#endif

layout(local_size_x_id = 5) in;
layout(constant_id = 0) const uint W_KN = 0;
layout(constant_id = 1) const uint ACT = 0;
layout(constant_id = 2) const uint HAS_BIAS = 0;
layout(constant_id = 3) const uint HAS_RESIDUAL = 0;
layout(constant_id = 4) const uint SG = 8;

#if TEXEL
layout(binding = 0) uniform samplerBuffer a_texels;
layout(binding = 1) uniform samplerBuffer w_texels;
#define LOAD_A(i) texelFetch(a_texels, int(i))
#define LOAD_W(i) texelFetch(w_texels, int(i))
#else
layout(std430, binding = 0) readonly buffer A { vec4 a[]; };
layout(std430, binding = 1) readonly buffer W { vec4 w[]; };
#define LOAD_A(i) a[i]
#define LOAD_W(i) w[i]
#endif
layout(std430, binding = 2) readonly buffer Bias { vec4 bias[]; };
layout(std430, binding = 3) readonly buffer R { vec4 res[]; };
layout(std430, binding = 4) writeonly buffer O { vec4 o[]; };
layout(push_constant) uniform Push {
  uint m, k4, n4;               // rows, K / 4, N / 4
  uint lda4, ldw4, ldo4, ldr4;  // row strides, vec4s
  uint a_batch4, w_batch4, o_batch4, r_batch4, bias_batch4;  // batch strides, vec4s
} p;

const uint WCOUNT = 4 * COLS4;          // W vec4s of one K step of the block
const uint NW = (WCOUNT + SG - 1) / SG;  // of them, loaded by each lane

void main() {
  const uint batch = gl_WorkGroupID.z;
  const uint lane = gl_SubgroupInvocationID;
  const uint m0 = gl_GlobalInvocationID.x * ROWS;
  const uint n4_0 = gl_WorkGroupID.y * COLS4;
  // No early return: the shuffles need every lane. Rows and columns past the end are clamped
  // for loading and skipped at the store.
  const uint a0 = batch * p.a_batch4, w0 = batch * p.w_batch4;
  uint arow[ROWS];
  [[unroll]] for (uint r = 0u; r < ROWS; ++r) arow[r] = a0 + min(m0 + r, p.m - 1u) * p.lda4;
  // This lane's W vec4s: KN holds (row 4q + i, columns of group j) at index i * COLS4 + j; NK
  // holds (column 4 (n4_0 + j) + i, K 4q..4q+3) at index j * 4 + i.
  uint waddr[NW];
  [[unroll]] for (uint r = 0u; r < NW; ++r) {
    const uint idx = min(r * SG + lane, WCOUNT - 1u);
    const uint i = W_KN == 1u ? idx / COLS4 : idx % 4u;
    const uint col = min(n4_0 + (W_KN == 1u ? idx % COLS4 : idx / 4u), p.n4 - 1u);
    waddr[r] = W_KN == 1u ? w0 + i * p.ldw4 + col : w0 + (col * 4u + i) * p.ldw4;
  }
  const uint wstep = W_KN == 1u ? 4u * p.ldw4 : 1u;

  vec4 acc[ROWS][COLS4];
  [[unroll]] for (uint r = 0u; r < ROWS; ++r) {
    [[unroll]] for (uint c = 0u; c < COLS4; ++c) acc[r][c] = vec4(0.0);
  }
  for (uint q = 0u; q < p.k4; ++q) {
    vec4 av[ROWS];
    [[unroll]] for (uint r = 0u; r < ROWS; ++r) av[r] = LOAD_A(arow[r] + q);
    vec4 mine[NW];
    [[unroll]] for (uint r = 0u; r < NW; ++r) mine[r] = LOAD_W(waddr[r] + q * wstep);
    [[unroll]] for (uint c = 0u; c < COLS4; ++c) {
      vec4 wk[4];  // wk[j] = W[4 q + j][4 columns of group c]
      if (W_KN == 1u) {
        [[unroll]] for (uint j = 0u; j < 4u; ++j) {
          const uint idx = j * COLS4 + c;
          wk[j] = subgroupShuffle(mine[idx / SG], idx % SG);
        }
      } else {
        vec4 t[4];  // t[i] = W[column 4 (n4_0 + c) + i][4 q .. 4 q + 3]
        [[unroll]] for (uint i = 0u; i < 4u; ++i) {
          const uint idx = c * 4u + i;
          t[i] = subgroupShuffle(mine[idx / SG], idx % SG);
        }
        [[unroll]] for (uint j = 0u; j < 4u; ++j) wk[j] = vec4(t[0][j], t[1][j], t[2][j], t[3][j]);
      }
      [[unroll]] for (uint r = 0u; r < ROWS; ++r) {
        acc[r][c] += wk[0] * av[r].x + wk[1] * av[r].y + wk[2] * av[r].z + wk[3] * av[r].w;
      }
    }
  }
  [[unroll]] for (uint r = 0u; r < ROWS; ++r) {
    const uint row = m0 + r;
    [[unroll]] for (uint c = 0u; c < COLS4; ++c) {
      const uint col = n4_0 + c;
      if (row < p.m && col < p.n4) {
        vec4 v = acc[r][c];
        if (HAS_BIAS == 1u) v += bias[batch * p.bias_batch4 + col];
        v = ep_activate4(v, ACT);
        if (HAS_RESIDUAL == 1u) v += res[batch * p.r_batch4 + row * p.ldr4 + col];
        o[batch * p.o_batch4 + row * p.ldo4 + col] = v;
      }
    }
  }
}
