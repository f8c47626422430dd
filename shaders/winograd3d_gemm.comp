#version 450
// Winograd F(2x2x2, 3x3x3) element-wise stage (ops/winograd3d): for each of the 64 points,
// M[point][oc][t] = sum over ic of U[point][oc][ic] V[point][ic][t], a batch of 64 GEMMs.
// The strided 3x3x3 convolution's implicit GEMM (ops/conv3d_gemm) is the same product with one
// point and the 27 taps x input vec4s as its input vec4s (DIRECT_OUT: bias, residual and
// activation applied here and the C4 volume written directly; tiles = output cells).
// The k2 s2 transposed convolution (ops/conv3d_gemm too) is that product with the input volume
// itself as V and 8 weight blocks per output block, one per output parity (a, b, c), parity
// fastest (SCATTER_OUT, with DIRECT_OUT): its store writes input cell (x, y, z) of parity block
// (a, b, c) to output cell (2x + a, 2y + b, 2z + c), so the 8 parities read one V in turn.
//
// Work split (lavapipe: an invocation is one SIMD lane, per-lane reads are gathers): an
// invocation computes NT tiles x MO output vec4s of one point. The tiles of a workgroup's
// lanes are consecutive (lane-contiguous texel reads); its lanes share the output block
// (gl_WorkGroupID.x) and the point (gl_WorkGroupID.z), so each subgroup lane loads a share of
// the weights and subgroup shuffles hand them to every lane. Workgroups of neighbouring blocks
// follow each other and read the same transformed input while it is in cache.
//
//   V  [CCHUNKS][64][CC][TPAD] vec4 (texels)           see winograd3d_input.comp
//   U  [blocks of this chunk][64][C4in][4][MO] vec4    (texels; FP16_W: uvec4 texels of 8 halves)
//   M  [64][blocks of this chunk * MO][TPAD] vec4      this chunk's range of M
//   (DIRECT_OUT: output [C4out][cells] vec4, bias [C4out] vec4, residual as output)
// (64 = p.points.)
// where U[..][ic4][ci][mo] holds output channels 4 (block * MO + mo) .. + 3 of input channel
// 4 ic4 + ci; padded channels are zero.
#extension GL_EXT_control_flow_attributes : require
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_shuffle : require
#ifndef NT
#define NT 4
#endif
#ifndef MO
#define MO 2
#endif
#ifndef FP16_W
#define FP16_W 0
#endif
#ifndef SCATTER_OUT
#define SCATTER_OUT 0
#endif
#ifndef DIRECT_OUT
#define DIRECT_OUT 0
#endif
// Bench-only probes (bench_winograd3d_probe.shaders.cmake; their products are no convolution):
// PROBE 1 reads its operands once per chunk and only perturbs them per input vec4, so the loop
// costs its shuffles and multiplies without its texel reads; PROBE 2 also drops the shuffles.
#ifndef PROBE
#define PROBE 0
#endif
#if DIRECT_OUT
#extension GL_GOOGLE_include_directive : require
#include "activation.glsl"
#endif

layout(local_size_x = 64) in;
layout(constant_id = 0) const uint SG = 8;  // subgroup size

layout(binding = 0) uniform samplerBuffer v_texels;
#if FP16_W
layout(binding = 1) uniform usamplerBuffer u_texels;
#else
layout(binding = 1) uniform samplerBuffer u_texels;
#endif
#if DIRECT_OUT
layout(constant_id = 1) const uint ACT = 0;
layout(constant_id = 2) const uint RESIDUAL = 0;  // 0 none, 1 before the activation, 2 after
layout(std430, binding = 2) writeonly buffer Output { vec4 m[]; };
layout(std430, binding = 3) readonly buffer Bias { vec4 bias[]; };
layout(std430, binding = 4) readonly buffer Residual { vec4 res[]; };
#else
layout(std430, binding = 2) writeonly buffer Products { vec4 m[]; };
#endif

layout(push_constant) uniform Push {
  uint c4in;
  uint cc;     // input channel vec4s per chunk of V
  uint tpad;
  uint tiles;
  uint ocv;    // output vec4s of this chunk (its blocks x MO): M's stride (DIRECT_OUT: C4out)
  uint points;
  uint block_offset;  // DIRECT_OUT: this chunk's first output block
#if SCATTER_OUT
  uint yi, zi;  // the input volume's Y and Z (its X: tiles / (yi zi))
#endif
} p;

const uint WC = 4 * MO;  // weight vec4s per input vec4

void main() {
  const uint lane = gl_SubgroupInvocationID;
  const uint block = gl_WorkGroupID.x;
  const uint point = gl_WorkGroupID.z;
  uint t[NT];
  [[unroll]] for (uint i = 0; i < NT; ++i) t[i] = min((gl_WorkGroupID.y * NT + i) * 64 + gl_LocalInvocationID.x, p.tiles - 1);

  vec4 acc[NT][MO];
  [[unroll]] for (uint i = 0; i < NT; ++i)
    [[unroll]] for (uint j = 0; j < MO; ++j) acc[i][j] = vec4(0.0);

  const uint w_point = (block * p.points + point) * p.c4in * WC;
  for (uint c0 = 0; c0 < p.c4in; c0 += p.cc) {
    const uint count = min(p.cc, p.c4in - c0);
    const uint v_chunk = ((c0 / p.cc) * p.points + point) * p.cc * p.tpad;
#if PROBE
    vec4 x0[NT], mine0[(WC + SG - 1) / SG];
    [[unroll]] for (uint i = 0; i < NT; ++i) x0[i] = texelFetch(v_texels, int(v_chunk + t[i]));
    [[unroll]] for (uint r = 0; r < (WC + SG - 1) / SG; ++r) mine0[r] = texelFetch(u_texels, int(w_point + c0 * WC + r * SG + lane));
#endif
    for (uint cl = 0; cl < count; ++cl) {
      vec4 x[NT];
#if PROBE
      [[unroll]] for (uint i = 0; i < NT; ++i) x[i] = x0[i] + float(cl);
#else
      [[unroll]] for (uint i = 0; i < NT; ++i) x[i] = texelFetch(v_texels, int(v_chunk + cl * p.tpad + t[i]));
#endif
      const uint w_base = w_point + (c0 + cl) * WC;
#if FP16_W
      // A texel holds two weight vec4s: lane l of round r has weights 2 (r SG + l) and + 1.
      vec4 mine[2 * ((WC / 2 + SG - 1) / SG)];
      [[unroll]] for (uint r = 0; r < (WC / 2 + SG - 1) / SG; ++r) {
        const uint idx = r * SG + lane;
        const uvec4 h = idx < WC / 2 ? texelFetch(u_texels, int(w_base / 2 + idx)) : uvec4(0);
        mine[2 * r] = vec4(unpackHalf2x16(h.x), unpackHalf2x16(h.y));
        mine[2 * r + 1] = vec4(unpackHalf2x16(h.z), unpackHalf2x16(h.w));
      }
#define WEIGHT(k) subgroupShuffle(mine[2 * (((k) / 2) / SG) + (k) % 2], ((k) / 2) % SG)
#else
      vec4 mine[(WC + SG - 1) / SG];
#if PROBE
      [[unroll]] for (uint r = 0; r < (WC + SG - 1) / SG; ++r) mine[r] = mine0[r] + float(cl);
#else
      [[unroll]] for (uint r = 0; r < (WC + SG - 1) / SG; ++r) {
        const uint idx = r * SG + lane;
        mine[r] = idx < WC ? texelFetch(u_texels, int(w_base + idx)) : vec4(0.0);
      }
#endif
#if PROBE == 2
#define WEIGHT(k) mine[(k) / SG]
#else
#define WEIGHT(k) subgroupShuffle(mine[(k) / SG], (k) % SG)
#endif
#endif
      [[unroll]] for (uint ci = 0; ci < 4; ++ci) {
        [[unroll]] for (uint j = 0; j < MO; ++j) {
          const vec4 w = WEIGHT(ci * MO + j);
          [[unroll]] for (uint i = 0; i < NT; ++i) acc[i][j] = fma(w, vec4(x[i][ci]), acc[i][j]);
        }
      }
    }
  }

  [[unroll]] for (uint i = 0; i < NT; ++i) {
    const uint ti = (gl_WorkGroupID.y * NT + i) * 64 + gl_LocalInvocationID.x;
    if (ti >= p.tiles) break;
#if SCATTER_OUT
    // Block (output block, parity (a, b, c)) of input cell (x, y, z): output cell (2x + a, 2y + b, 2z + c).
    const uint pair = p.block_offset + block, parity = pair % 8u;
    const uint zi = ti % p.zi, yi = (ti / p.zi) % p.yi, xi = ti / (p.zi * p.yi);
    const uint cell = ((2 * xi + (parity >> 2)) * 2 * p.yi + 2 * yi + ((parity >> 1) & 1u)) * 2 * p.zi + 2 * zi + (parity & 1u);
    [[unroll]] for (uint j = 0; j < MO; ++j) {
      const uint oc4 = (pair / 8u) * MO + j;
      if (oc4 >= p.ocv) break;
      const uint o = oc4 * 8 * p.tiles + cell;
      vec4 v = acc[i][j] + bias[oc4];
      if (RESIDUAL == 1) v += res[o];
      v = ep_activate4(v, ACT);
      if (RESIDUAL == 2) v += res[o];
      m[o] = v;
    }
#elif DIRECT_OUT
    [[unroll]] for (uint j = 0; j < MO; ++j) {
      const uint oc4 = (p.block_offset + block) * MO + j;
      if (oc4 >= p.ocv) break;
      const uint o = oc4 * p.tiles + ti;
      vec4 v = acc[i][j] + bias[oc4];
      if (RESIDUAL == 1) v += res[o];
      v = ep_activate4(v, ACT);
      if (RESIDUAL == 2) v += res[o];
      m[o] = v;
    }
#else
    [[unroll]] for (uint j = 0; j < MO; ++j) m[(point * p.ocv + block * MO + j) * p.tpad + ti] = acc[i][j];
#endif
  }
}
