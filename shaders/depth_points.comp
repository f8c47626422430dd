#version 450
// The depth-to-points op family (see runtime/ops/depth_points.h). One dispatch per MODE, both
// over the pixel capacity (pixel i = v * W + u, row-major):
//   0 flag   flags[i] = 1 where pixel i holds a valid depth; invocation 0 writes
//            counts[pixels] = W * H, the element count of the prefix scan that follows
//   1 emit   the valid pixel of rank r = prefix[i] is point k of the stride sample when
//            floor(k * n / B) == r (n valid pixels, budget B); it is unprojected into points[k];
//            invocation 0 writes counts[points] = min(n, B)
// Everything that varies per frame is in the parameter block (written by the host) or a counter.
//   EXACT_F64 = 1: float64 with `precise` (no contraction): bit-equal to the reference.
//   INDEX_I64 = 1: 64-bit sampling arithmetic; 0: the same results with 32-bit words only.
#ifndef EXACT_F64
#define EXACT_F64 1
#endif
#ifndef INDEX_I64
#define INDEX_I64 1
#endif
#if INDEX_I64
#extension GL_EXT_shader_explicit_arithmetic_types_int64 : require
#endif

layout(local_size_x = 256) in;
layout(constant_id = 0) const uint MODE = 0;

layout(std430, binding = 0) readonly buffer Depth { uint depth_words[]; };  // 2 uint16 pixels per word
layout(std430, binding = 1) readonly buffer Params {
  uint width, height;
  uint raw_lo, raw_hi;   // kept raws (range limits as raw bounds; 1..65535 without)
  uint invalid_raw;      // counts as 0 (7-Scenes: 65535); 0: none
  uint budget;
  uint reserved0, reserved1;
  vec4 k32;              // fx, fy, cx, cy
  vec4 shift32;          // x: depth_shift
  vec4 m32[3];           // rows 0..2 of M = A * T_cam2world
#if EXACT_F64
  double k64[4];
  double m64[12];
  double shift64[2];
#endif
} p;
layout(std430, binding = 2) buffer Flags { uint flags[]; };
layout(std430, binding = 3) readonly buffer Prefix { uint prefix[]; };
layout(std430, binding = 4) writeonly buffer Points { vec4 points[]; };
layout(std430, binding = 5) buffer Counts { uint counts[]; };

layout(push_constant) uniform Push {
  uint pixel_capacity;
  uint point_capacity;
  uint pixels_slot;  // counts[] slots
  uint valid_slot;
  uint points_slot;
} c;

uint item() { return gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x; }

uint frame_pixels() { return min(p.width * p.height, c.pixel_capacity); }

uint raw_depth(uint i) { return (depth_words[i >> 1] >> ((i & 1u) * 16u)) & 0xFFFFu; }

bool valid_raw(uint raw) { return raw != 0u && raw != p.invalid_raw && raw >= p.raw_lo && raw <= p.raw_hi; }

#if INDEX_I64
uint mul_div(uint a, uint b, uint d) { return uint((uint64_t(a) * uint64_t(b)) / uint64_t(d)); }
uint mul_div_up(uint a, uint b, uint d) { return uint((uint64_t(a) * uint64_t(b) + uint64_t(d - 1u)) / uint64_t(d)); }
#else
// floor(a * b / d) and its remainder for a < d <= 2^31 (both callers have a < d, and
// record_depth_points caps pixels and points at 2^31), so the quotient fits 32 bits: long
// division of the 64-bit product, one bit at a time; r < d keeps 2 r + 1 below 2^32.
uint mul_div_rem(uint a, uint b, uint d, out uint rem) {
  uint hi, lo;
  umulExtended(a, b, hi, lo);
  uint q = 0u, r = hi;  // hi < d
  for (int bit = 31; bit >= 0; --bit) {
    r = (r << 1) | ((lo >> uint(bit)) & 1u);
    q <<= 1;
    if (r >= d) {
      r -= d;
      q |= 1u;
    }
  }
  rem = r;
  return q;
}
uint mul_div(uint a, uint b, uint d) {
  uint r;
  return mul_div_rem(a, b, d, r);
}
uint mul_div_up(uint a, uint b, uint d) {
  uint r;
  const uint q = mul_div_rem(a, b, d, r);
  return q + (r != 0u ? 1u : 0u);
}
#endif

vec3 unproject(uint i, uint raw) {
  const uint w = p.width;
  const uint u = i % w, v = i / w;
#if EXACT_F64
  precise double d = double(raw) / p.shift64[0];
  precise double x = ((double(u) - p.k64[2]) * d) / p.k64[0];
  precise double y = ((double(v) - p.k64[3]) * d) / p.k64[1];
  precise double z = d;
  precise double gx = ((p.m64[0] * x + p.m64[1] * y) + p.m64[2] * z) + p.m64[3];
  precise double gy = ((p.m64[4] * x + p.m64[5] * y) + p.m64[6] * z) + p.m64[7];
  precise double gz = ((p.m64[8] * x + p.m64[9] * y) + p.m64[10] * z) + p.m64[11];
  return vec3(float(gx), float(gy), float(gz));
#else
  precise float d = float(raw) / p.shift32.x;
  precise float x = ((float(u) - p.k32.z) * d) / p.k32.x;
  precise float y = ((float(v) - p.k32.w) * d) / p.k32.y;
  precise float z = d;
  precise vec3 g;
  for (int r = 0; r < 3; ++r) g[r] = ((p.m32[r].x * x + p.m32[r].y * y) + p.m32[r].z * z) + p.m32[r].w;
  return g;
#endif
}

void main() {
  const uint i = item();
  const uint pixels = frame_pixels();
  if (MODE == 0) {
    if (i == 0u) counts[c.pixels_slot] = pixels;
    if (i >= pixels) return;
    flags[i] = valid_raw(raw_depth(i)) ? 1u : 0u;
    return;
  }
  // MODE 1
  const uint n = counts[c.valid_slot];
  const uint budget = min(p.budget, c.point_capacity);
  if (i == 0u) counts[c.points_slot] = min(n, budget);
  if (i >= pixels || flags[i] == 0u) return;
  const uint r = prefix[i];
  uint k = r;
  if (n > budget) {
    // The k with floor(k n / B) = r is k = ceil(r B / n), when it exists (n > B: at most one).
    k = mul_div_up(r, budget, n);
    if (k >= budget || mul_div(k, n, budget) != r) return;
  }
  points[k] = vec4(unproject(i, raw_depth(i)), 0.0);
}
