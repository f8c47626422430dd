#version 450
// out[M][N] = act(A[M][K] * W + bias) + residual: the shared-memory tiled variant of ops/matmul
// for GPUs (the `gpu` kernel profile).
//
// A workgroup of 16 x 16 invocations computes a 64 x 64 block of out; each invocation 4 rows
// (ty + 16 i) by one vec4 of columns (tx). Per chunk of 16 along K the workgroup stages the
// 64 x 16 slice of A and the 16 x 64 slice of W in shared memory (one vec4 load per invocation
// each, coalesced along K for A and NK weights, along N for KN weights), then every invocation
// runs 16 steps of 4 FMAs from shared memory.
//
// FP16 (the `+fp16` profile, for fp16-stored weights): the slices are staged as halves and each
// chunk's 16 products are summed in fp16 (packed f16vec4 FMAs), then added to the fp32
// accumulators: the fp16 error is bounded by 16 terms, not by K.
// FP16_W: W holds IEEE halves, 4 per 64-bit element (ops/half.h), as in matmul.comp.
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "activation.glsl"
#if defined(FP16)
#extension GL_EXT_shader_explicit_arithmetic_types_float16 : require
#define SFLOAT float16_t
#define SVEC4 f16vec4
#else
#define SFLOAT float
#define SVEC4 vec4
#endif

layout(local_size_x = 16, local_size_y = 16) in;
layout(constant_id = 0) const uint W_KN = 0;
layout(constant_id = 1) const uint ACT = 0;
layout(constant_id = 2) const uint HAS_BIAS = 0;
layout(constant_id = 3) const uint HAS_RESIDUAL = 0;

layout(std430, binding = 0) readonly buffer A { vec4 a[]; };
#ifdef FP16_W
layout(std430, binding = 1) readonly buffer W { uvec2 wh[]; };
vec4 w_at(uint i) { const uvec2 h = wh[i]; return vec4(unpackHalf2x16(h.x), unpackHalf2x16(h.y)); }
#else
layout(std430, binding = 1) readonly buffer W { vec4 w[]; };
vec4 w_at(uint i) { return w[i]; }
#endif
layout(std430, binding = 2) readonly buffer Bias { vec4 bias[]; };
layout(std430, binding = 3) readonly buffer R { vec4 res[]; };
layout(std430, binding = 4) writeonly buffer O { vec4 o[]; };
layout(push_constant) uniform Push {
  uint m, k4, n4;
  uint lda4, ldw4, ldo4, ldr4;
  uint a_batch4, w_batch4, o_batch4, r_batch4, bias_batch4;
} p;

shared SFLOAT a_tile[16][64];  // [k][row]
shared SVEC4 w_tile[16][16];   // [k][column vec4]

void main() {
  const uint tx = gl_LocalInvocationID.x, ty = gl_LocalInvocationID.y;
  const uint t = ty * 16u + tx;
  const uint batch = gl_WorkGroupID.z;
  const uint row0 = gl_WorkGroupID.x * 64u, col4_0 = gl_WorkGroupID.y * 16u;
  const uint a0 = batch * p.a_batch4, w0 = batch * p.w_batch4;
  vec4 acc[4];
  [[unroll]] for (uint i = 0u; i < 4u; ++i) acc[i] = vec4(0.0);
  for (uint q0 = 0u; q0 < p.k4; q0 += 4u) {
    {  // A: invocation t loads row t / 4, K vec4 q0 + t % 4
      const uint r = t / 4u, q = q0 + t % 4u, row = row0 + r;
      const vec4 v = row < p.m && q < p.k4 ? a[a0 + row * p.lda4 + q] : vec4(0.0);
      [[unroll]] for (uint j = 0u; j < 4u; ++j) a_tile[(t % 4u) * 4u + j][r] = SFLOAT(v[j]);
    }
    if (W_KN == 1u) {  // W row q0 * 4 + t / 16, column vec4 t % 16
      const uint k = q0 * 4u + t / 16u, col = col4_0 + t % 16u;
      const vec4 v = k < p.k4 * 4u && col < p.n4 ? w_at(w0 + k * p.ldw4 + col) : vec4(0.0);
      w_tile[t / 16u][t % 16u] = SVEC4(v);
    } else {  // W column t / 4, K vec4 q0 + t % 4: scattered into 4 rows of the tile
      const uint n = col4_0 * 4u + t / 4u, q = q0 + t % 4u;
      const vec4 v = n < p.n4 * 4u && q < p.k4 ? w_at(w0 + n * p.ldw4 + q) : vec4(0.0);
      [[unroll]] for (uint j = 0u; j < 4u; ++j) w_tile[(t % 4u) * 4u + j][t / 16u][(t / 4u) % 4u] = SFLOAT(v[j]);
    }
    barrier();
#if defined(FP16)
    f16vec4 part[4];
    [[unroll]] for (uint i = 0u; i < 4u; ++i) part[i] = f16vec4(0.0);
    [[unroll]] for (uint k = 0u; k < 16u; ++k) {
      const f16vec4 wv = w_tile[k][tx];
      [[unroll]] for (uint i = 0u; i < 4u; ++i) part[i] = fma(f16vec4(a_tile[k][ty + 16u * i]), wv, part[i]);
    }
    [[unroll]] for (uint i = 0u; i < 4u; ++i) acc[i] += vec4(part[i]);
#else
    [[unroll]] for (uint k = 0u; k < 16u; ++k) {
      const vec4 wv = w_tile[k][tx];
      [[unroll]] for (uint i = 0u; i < 4u; ++i) acc[i] = fma(vec4(a_tile[k][ty + 16u * i]), wv, acc[i]);
    }
#endif
    barrier();
  }
  const uint col = col4_0 + tx;
  if (col >= p.n4) return;
  [[unroll]] for (uint i = 0u; i < 4u; ++i) {
    const uint row = row0 + ty + 16u * i;
    if (row < p.m) {
      vec4 v = acc[i];
      if (HAS_BIAS == 1u) v += bias[batch * p.bias_batch4 + col];
      v = ep_activate4(v, ACT);
      if (HAS_RESIDUAL == 1u) v += res[batch * p.r_batch4 + row * p.ldr4 + col];
      o[batch * p.o_batch4 + row * p.ldo4 + col] = v;
    }
  }
}
