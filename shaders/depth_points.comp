#version 450
// The depth-to-points op family (see runtime/ops/depth_points.h). Pixels i = v * W + u
// (row-major) are grouped in chunks of 16. One dispatch per MODE:
//   0 count  one invocation per chunk j: counts16[j] = its valid pixels; invocation 0 writes
//            counts[chunks] = ceil(W * H / 16), the element count of the prefix scan after it
//   1 emit   one invocation per output row k < min(n, B) (n valid pixels, budget B): the
//            sampled rank r = k if n <= B, else floor(k * n / B); the chunk holding rank r is
//            found by binary search of the scanned counts, the pixel inside it by its valid
//            mask; unprojected into points[k]. Invocation 0 writes counts[points] = min(n, B).
// So the float64 work and the divisions scale with the points written, not with the pixels.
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

layout(local_size_x = 64) in;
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
layout(std430, binding = 2) writeonly buffer Counts16 { uint counts16[]; };  // valid pixels per chunk
layout(std430, binding = 3) readonly buffer Prefix { uint prefix[]; };
layout(std430, binding = 4) writeonly buffer Points { vec4 points[]; };
layout(std430, binding = 5) buffer Counts { uint counts[]; };

layout(push_constant) uniform Push {
  uint pixel_capacity;
  uint point_capacity;
  uint chunks_slot;  // counts[] slots
  uint valid_slot;
  uint points_slot;
} c;

uint item() { return gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x; }

const uint CHUNK = 16u;

uint frame_pixels() { return min(p.width * p.height, c.pixel_capacity); }

uint raw_depth(uint i) { return (depth_words[i >> 1] >> ((i & 1u) * 16u)) & 0xFFFFu; }

bool valid_raw(uint raw) { return raw != 0u && raw != p.invalid_raw && raw >= p.raw_lo && raw <= p.raw_hi; }

// Bit t set where pixel 16 j + t is in the frame and valid.
uint chunk_mask(uint j, uint pixels) {
  uint mask = 0u;
  for (uint w = 0u; w < CHUNK / 2u; ++w) {
    const uint i = j * CHUNK + 2u * w;
    const uint word = i < pixels ? depth_words[i >> 1] : 0u;
    if (valid_raw(word & 0xFFFFu)) mask |= 1u << (2u * w);
    if (i + 1u < pixels && valid_raw(word >> 16)) mask |= 2u << (2u * w);
  }
  return mask;
}

// Position of the set bit with `skip` set bits below it (skip < bitCount(mask) <= 16), by
// halving: four fixed steps, no data-dependent loop.
uint nth_set_bit(uint mask, uint skip) {
  uint pos = 0u;
  for (uint width = CHUNK / 2u; width > 0u; width >>= 1) {
    const uint low = mask & ((1u << width) - 1u);
    const uint below = uint(bitCount(low));
    if (skip >= below) {
      skip -= below;
      mask >>= width;
      pos += width;
    } else {
      mask = low;
    }
  }
  return pos;
}

#if INDEX_I64
uint mul_div(uint a, uint b, uint d) { return uint((uint64_t(a) * uint64_t(b)) / uint64_t(d)); }
#else
// floor(a * b / d) for a < d <= 2^31 (the caller has k < B, and record_depth_points caps
// points at 2^31), so the quotient fits 32 bits: long division of the 64-bit product, one bit
// at a time; r < d keeps 2 r + 1 below 2^32.
uint mul_div(uint a, uint b, uint d) {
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
  return q;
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
  const uint pixels = frame_pixels();
  if (MODE == 0) {
    const uint j = item();
    const uint chunks = (pixels + CHUNK - 1u) / CHUNK;
    if (j == 0u) counts[c.chunks_slot] = chunks;
    if (j >= chunks) return;
    counts16[j] = bitCount(chunk_mask(j, pixels));
    return;
  }
  // MODE 1
  const uint k = item();
  const uint n = counts[c.valid_slot];
  const uint budget = min(p.budget, c.point_capacity);
  const uint rows = min(n, budget);
  if (k == 0u) counts[c.points_slot] = rows;
  if (k >= rows) return;
  uint r = k;
  if (n > budget) r = mul_div(k, n, budget);  // a uniform branch: no division when all are kept
  // The last chunk whose first rank is <= r holds rank r (prefix[0] = 0; empty chunks share
  // their successor's first rank).
  uint lo = 0u, hi = counts[c.chunks_slot];
  while (hi - lo > 1u) {
    const uint mid = (lo + hi) >> 1;
    if (prefix[mid] <= r) lo = mid;
    else hi = mid;
  }
  const uint i = lo * CHUNK + nth_set_bit(chunk_mask(lo, pixels), r - prefix[lo]);
  points[k] = vec4(unproject(i, raw_depth(i)), 0.0);
}
