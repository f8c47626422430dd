#version 450
// out[M][N] = act(A[M][K] * W + bias) + residual, fp32 arithmetic.
//
// Each invocation keeps a ROWS x (4 * COLS4) tile of out in registers and walks K in steps of 4
// with vec4 loads. A workgroup is 64 invocations on consecutive row groups of one column group
// (gl_WorkGroupID.y), so all of them read the same W vec4s; the batch is gl_WorkGroupID.z.
//
// Measured on lavapipe (bench/bench_matmul.cpp): every SSBO load inside a loop is a per-lane
// loop of scalar loads, uniform address or not; only loads outside all control flow whose
// address comes from push constants and constants become one broadcast. A fully unrolled
// variant built on that (W through broadcasts, one dispatch per column block and k-chunk) was
// no faster and took 5 to 150 s of JIT per pipeline, so this kernel keeps the K loop and the
// register tile that measured fastest. Sharing W loads across a subgroup (subgroupBroadcast)
// measured slower.
//
// FP16_W: W holds IEEE halves, two per 32-bit word (unpackHalf2x16); arithmetic stays fp32.
// LOAD64 (devices with shaderInt64): A and W are read as 64-bit words, two per vec4 (one for
// fp16 W). lavapipe's per-lane load costs the same per component whatever its width, so this
// halves the cost of the loads that bound this kernel.
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "activation.glsl"

layout(local_size_x = 64) in;
layout(constant_id = 0) const uint ROWS = 4;
layout(constant_id = 1) const uint COLS4 = 2;
layout(constant_id = 2) const uint W_KN = 0;  // 1: W is [K][N]; 0: W is [N][K]
layout(constant_id = 3) const uint ACT = 0;
layout(constant_id = 4) const uint HAS_BIAS = 0;
layout(constant_id = 5) const uint HAS_RESIDUAL = 0;

#ifdef LOAD64
#extension GL_ARB_gpu_shader_int64 : require
vec4 floats4(u64vec2 v) { return uintBitsToFloat(uvec4(unpackUint2x32(v.x), unpackUint2x32(v.y))); }
vec4 halves4(uint64_t v) { uvec2 h = unpackUint2x32(v); return vec4(unpackHalf2x16(h.x), unpackHalf2x16(h.y)); }
layout(std430, binding = 0) readonly buffer A { u64vec2 a[]; };
vec4 a_at(uint i) { return floats4(a[i]); }
#ifdef FP16_W
layout(std430, binding = 1) readonly buffer W { uint64_t wh[]; };  // 4 halves per element
vec4 w_at(uint i) { return halves4(wh[i]); }
#else
layout(std430, binding = 1) readonly buffer W { u64vec2 w[]; };
vec4 w_at(uint i) { return floats4(w[i]); }
#endif
#else
layout(std430, binding = 0) readonly buffer A { vec4 a[]; };
vec4 a_at(uint i) { return a[i]; }
#ifdef FP16_W
layout(std430, binding = 1) readonly buffer W { uvec2 wh[]; };  // 4 halves per element
vec4 w_at(uint i) { uvec2 h = wh[i]; return vec4(unpackHalf2x16(h.x), unpackHalf2x16(h.y)); }
#else
layout(std430, binding = 1) readonly buffer W { vec4 w[]; };
vec4 w_at(uint i) { return w[i]; }
#endif
#endif
layout(std430, binding = 2) readonly buffer Bias { vec4 bias[]; };
layout(std430, binding = 3) readonly buffer R { vec4 res[]; };
layout(std430, binding = 4) writeonly buffer O { vec4 o[]; };
layout(push_constant) uniform Push {
  uint m, k4, n4;  // rows, K / 4, N / 4
  uint lda4, ldw4, ldo4, ldr4;  // row strides, vec4s
  uint a_batch4, w_batch4, o_batch4, r_batch4, bias_batch4;  // batch strides, vec4s
} p;

void main() {
  uint batch = gl_WorkGroupID.z;
  uint m0 = gl_GlobalInvocationID.x * ROWS;
  uint n4_0 = gl_WorkGroupID.y * COLS4;
  if (m0 >= p.m) return;
  uint a0 = batch * p.a_batch4, w0 = batch * p.w_batch4;
  // Rows and columns past the end are clamped for loading and skipped at the store.
  uint arow[ROWS];
  [[unroll]] for (uint r = 0u; r < ROWS; ++r) arow[r] = a0 + min(m0 + r, p.m - 1u) * p.lda4;
  uint wcol[COLS4];
  [[unroll]] for (uint c = 0u; c < COLS4; ++c) wcol[c] = min(n4_0 + c, p.n4 - 1u);
  vec4 acc[ROWS][COLS4];
  [[unroll]] for (uint r = 0u; r < ROWS; ++r) {
    [[unroll]] for (uint c = 0u; c < COLS4; ++c) acc[r][c] = vec4(0.0);
  }
  for (uint q = 0u; q < p.k4; ++q) {
    vec4 av[ROWS];
    [[unroll]] for (uint r = 0u; r < ROWS; ++r) av[r] = a_at(arow[r] + q);
    [[unroll]] for (uint c = 0u; c < COLS4; ++c) {
      vec4 wk[4];  // wk[j] = W[4 q + j][4 columns]
      if (W_KN == 1u) {
        [[unroll]] for (uint j = 0u; j < 4u; ++j) wk[j] = w_at(w0 + (q * 4u + j) * p.ldw4 + wcol[c]);
      } else {
        vec4 t[4];  // t[i] = W[column i][4 q .. 4 q + 3]
        [[unroll]] for (uint i = 0u; i < 4u; ++i) t[i] = w_at(w0 + (wcol[c] * 4u + i) * p.ldw4 + q);
        [[unroll]] for (uint j = 0u; j < 4u; ++j) wk[j] = vec4(t[0][j], t[1][j], t[2][j], t[3][j]);
      }
      [[unroll]] for (uint r = 0u; r < ROWS; ++r) {
        [[unroll]] for (uint j = 0u; j < 4u; ++j) acc[r][c] = fma(vec4(av[r][j]), wk[j], acc[r][c]);
      }
    }
  }
  [[unroll]] for (uint r = 0u; r < ROWS; ++r) {
    uint row = m0 + r;
    [[unroll]] for (uint c = 0u; c < COLS4; ++c) {
      uint col = n4_0 + c;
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
