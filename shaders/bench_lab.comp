#version 450
// Micro-benchmarks for the matmul design (bench/bench_matmul.cpp), not used by any op.
//   FMA_PEAK: ACC independent vec4 FMA chains per invocation, no memory traffic in the loop.
//   LOAD:     one vec4 load per loop iteration; MODE (spec 0) picks the access:
//             0 SSBO, address uniform across the workgroup; 1 SSBO, address per invocation;
//             2 UBO, uniform; 3 UBO, per invocation; 4 shared, uniform; 5 shared, per invocation;
//             6 no load (the loop's own cost).
//   STRAIGHT: 64 vec4 loads without a loop around them; PER_LANE picks the address: 0 from push
//             constants only, 1 per invocation, 2 from gl_WorkGroupID (uniform, but not provably
//             so for Mesa 22.3); FROM_UBO reads the UBO; UNROLL_ATTR writes them as an
//             [[unroll]] loop instead of macros.
#extension GL_EXT_control_flow_attributes : require

layout(local_size_x = 64) in;
layout(constant_id = 0) const uint MODE = 0;

#ifdef TEXEL
layout(binding = 0) uniform samplerBuffer dt;  // the same bytes as vec4 texels
#else
layout(std430, binding = 0) readonly buffer D { vec4 d[]; };
#endif
layout(std140, binding = 1) uniform U { vec4 u[4096]; };
layout(std430, binding = 2) writeonly buffer O { vec4 o[]; };
layout(push_constant) uniform Push {
  uint iterations;
  uint mask;  // a power of two minus one, below 4096
} p;

#ifdef FMA_PEAK
void main() {
  float s = float(gl_LocalInvocationIndex) * 1e-3 + float(p.mask);
  vec4 m = vec4(0.999), c = vec4(1e-3);
  vec4 acc[ACC];
  for (int j = 0; j < ACC; ++j) acc[j] = vec4(s + float(j));
  for (uint i = 0u; i < p.iterations; ++i) {
    for (int r = 0; r < 8; ++r) {
      for (int j = 0; j < ACC; ++j) acc[j] = fma(acc[j], m, c);
    }
  }
  vec4 sum = vec4(0.0);
  for (int j = 0; j < ACC; ++j) sum += acc[j];
  o[gl_GlobalInvocationID.x] = sum;
}
#elif defined(STRAIGHT)
// 64 loads in straight-line code (no loop around them): PER_LANE 0 = address uniform across the
// workgroup, 1 = per invocation. `iterations` is unused.
#ifdef FROM_UBO
#define SRC u
#else
#define SRC d
#endif
#define L4(i) acc += SRC[(base + (i) * 5u) & p.mask]; acc += SRC[(base + (i) * 5u + 5u) & p.mask]; \
              acc += SRC[(base + (i) * 5u + 10u) & p.mask]; acc += SRC[(base + (i) * 5u + 15u) & p.mask];
#define L16(i) L4(i) L4(i + 4u) L4(i + 8u) L4(i + 12u)
void main() {
  // PER_LANE 2: uniform but from the workgroup id; 0: from push constants only.
  uint base = PER_LANE == 1 ? gl_LocalInvocationIndex * 3u : PER_LANE == 2 ? gl_WorkGroupID.x * 7u : p.iterations;
  vec4 acc = vec4(0.0);
#ifdef UNROLL_ATTR
  // The same 64 loads from a loop the compiler must unroll.
  [[unroll]] for (uint i = 0u; i < 64u; ++i) acc += d[(base + i * 5u) & p.mask];
#else
  L16(0u) L16(16u) L16(32u) L16(48u)
#endif
  o[gl_GlobalInvocationID.x] = acc;
}
#elif defined(TEXEL)
// Per-lane (PER_LANE 1) or uniform (0) vec4 reads through a texel buffer (texelFetch).
void main() {
  uint lane = gl_LocalInvocationIndex;
  vec4 acc = vec4(0.0);
  for (uint k = 0u; k < p.iterations; ++k) {
    uint a = PER_LANE == 1 ? (k * 64u + lane) & p.mask : (k * 5u) & p.mask;
    acc += texelFetch(dt, int(a));
  }
  o[gl_GlobalInvocationID.x] = acc;
}
#elif defined(WIDE64)
// Per-lane loads of 4 floats as one vec4 (WIDE64 0) or as two 64-bit words (WIDE64 1): is the
// cost per component?
#extension GL_ARB_gpu_shader_int64 : require
layout(std430, binding = 0) readonly buffer D64 { u64vec2 d64[]; };
void main() {
  uint lane = gl_LocalInvocationIndex;
  vec4 acc = vec4(0.0);
  for (uint k = 0u; k < p.iterations; ++k) {
    uint per = (k * 64u + lane) & p.mask;
    if (WIDE64 == 1) {
      u64vec2 v = d64[per];
      acc += vec4(unpackUint2x32(v.x), unpackUint2x32(v.y));
    } else {
      acc += d[per];
    }
  }
  o[gl_GlobalInvocationID.x] = acc;
}
#else
shared vec4 sh[1024];
void main() {
  uint lane = gl_LocalInvocationIndex;
  if (MODE >= 4u) {
    for (uint i = lane; i < 1024u; i += 64u) sh[i] = d[i];
    barrier();
  }
  vec4 acc = vec4(0.0);
  for (uint k = 0u; k < p.iterations; ++k) {
    uint uni = (k * 5u) & p.mask;
    uint per = (k * 64u + lane) & p.mask;
    if (MODE == 0u) acc += d[uni];
    else if (MODE == 1u) acc += d[per];
    else if (MODE == 2u) acc += u[uni];
    else if (MODE == 3u) acc += u[per];
    else if (MODE == 4u) acc += sh[uni & 1023u];
    else if (MODE == 5u) acc += sh[per & 1023u];
    else acc += vec4(float(uni), float(per), 0.0, 1.0);
  }
  o[gl_GlobalInvocationID.x] = acc;
}
#endif
