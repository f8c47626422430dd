#version 450
// Kernel maps of MinkowskiEngine convolutions, built from the input set's hash table:
//   nbr[o * K + k] = row of (coord(o) + offset(k) * t_in) in the input set, or 0xFFFFFFFF.
// Offsets per axis: K1 = 3 -> (i - 1) * t_in, K1 = 2 -> i * t_in, K1 = 1 -> 0, with
// k = ix + K1 * iy + K1^2 * iz (x fastest), as ME's kernel index and weight layout.
#extension GL_GOOGLE_include_directive : require
#include "voxel_hash.glsl"

layout(local_size_x = 64) in;
layout(constant_id = 0) const uint K1 = 3;

layout(std430, binding = 0) readonly buffer CoordsOut { ivec4 coords_out[]; };
layout(std430, binding = 1) readonly buffer Keys { uint64_t keys[]; };
layout(std430, binding = 2) readonly buffer Rows { uint rows[]; };
layout(std430, binding = 3) writeonly buffer Nbr { uint nbr[]; };
layout(std430, binding = 4) readonly buffer Counts { uint counts[]; };
layout(push_constant) uniform Push {
  uint table_mask;
  int t_in;           // tensor stride of the input set (input-voxel units)
  uint out_count;     // counts[] slot
  uint out_capacity;
} p;

uint find_row(ivec3 c) {
  if (!coord_in_key_range(c)) return kNone;
  const uint64_t key = pack_key(c);
  uint s = hash_home(key, p.table_mask);
  for (uint probe = 0; probe < kMaxProbes; ++probe) {
    const uint64_t k = keys[s];
    if (k == key) return rows[s];
    if (k == kEmptyKey) return kNone;
    s = (s + 1u) & p.table_mask;
  }
  return kNone;
}

void main() {
  const uint o = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  if (o >= min(counts[p.out_count], p.out_capacity)) return;
  const ivec3 c = coords_out[o].xyz;
  const uint K = K1 * K1 * K1;
  const int center = K1 == 3 ? 1 : 0;
  for (uint k = 0; k < K; ++k) {
    const ivec3 i = ivec3(int(k % K1), int((k / K1) % K1), int(k / (K1 * K1)));
    nbr[o * K + k] = find_row(c + (i - center) * p.t_in);
  }
}
