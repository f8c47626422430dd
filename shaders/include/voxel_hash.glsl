// Open-addressing hash of integer voxel coordinates on the device, lock-free with 64-bit
// compare-and-swap: each slot's key is written once and never moves, so concurrent inserts of
// one coordinate agree on its slot. Coordinates are biased into 21 bits per axis.
#ifndef EP_VOXEL_HASH_GLSL
#define EP_VOXEL_HASH_GLSL
#extension GL_EXT_shader_explicit_arithmetic_types_int64 : require
#extension GL_EXT_shader_atomic_int64 : require

const uint64_t kEmptyKey = 0xFFFFFFFFFFFFFFFFul;
const uint kNone = 0xFFFFFFFFu;
const int kCoordBias = 1 << 20;
const uint kMaxProbes = 128u;

bool coord_in_key_range(ivec3 c) {
  return all(greaterThanEqual(c, ivec3(-kCoordBias))) && all(lessThan(c, ivec3(kCoordBias)));
}

uint64_t pack_key(ivec3 c) {
  const uvec3 u = uvec3(c + kCoordBias);
  return (uint64_t(u.x) << 42) | (uint64_t(u.y) << 21) | uint64_t(u.z);
}

ivec3 unpack_key(uint64_t k) {
  const uint mask = (1u << 21) - 1u;
  return ivec3(int(uint(k >> 42) & mask), int(uint(k >> 21) & mask), int(uint(k) & mask)) - kCoordBias;
}

// The home slot: the key through a full 64-bit mix (splitmix64's finalizer), so that every key
// bit reaches the low bits a small table uses. (A bare multiply leaves the x bits, the highest,
// out of them: rows along x all started at one slot and long scenes ran out of probes.)
uint hash_home(uint64_t key, uint mask) {
  uint64_t h = key * 0x9E3779B97F4A7C15ul;
  h ^= h >> 29;
  h *= 0xBF58476D1CE4E5B9ul;
  h ^= h >> 32;
  return uint(h) & mask;
}

// floor(a / b) for b > 0, correct for negative a.
int floor_div(int a, int b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }
ivec3 floor_div3(ivec3 a, int b) { return ivec3(floor_div(a.x, b), floor_div(a.y, b), floor_div(a.z, b)); }

#endif
