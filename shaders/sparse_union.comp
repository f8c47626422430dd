#version 450
// Union of two sparse tensors with one stride (MinkowskiEngine's a + b over different maps):
// a's rows in their order, then b's rows not in a, in their order; features summed where both.
//   MODE 0 (b rows): look b's coordinate up in a's table; flag the new ones
//   MODE 1 (b rows): destination row = a's row, or a_rows + prefix; write new coordinates
//   MODE 2 (a rows): copy a's coordinates and features
//   MODE 3 (b rows): add b's features into their destination (rows are distinct: no races)
//   MODE 4: union row count = a_rows + new
// Runs after MODE 2 finished for MODE 3 (the graph inserts the barrier).
#extension GL_GOOGLE_include_directive : require
#include "voxel_hash.glsl"

layout(local_size_x = 64) in;
layout(constant_id = 0) const uint MODE = 0;

layout(std430, binding = 0) readonly buffer ACoords { ivec4 a_coords[]; };
layout(std430, binding = 1) readonly buffer AFeats { vec4 a_feats[]; };
layout(std430, binding = 2) readonly buffer AKeys { uint64_t a_keys[]; };
layout(std430, binding = 3) readonly buffer ARows { uint a_rows[]; };
layout(std430, binding = 4) readonly buffer BCoords { ivec4 b_coords[]; };
layout(std430, binding = 5) readonly buffer BFeats { vec4 b_feats[]; };
layout(std430, binding = 6) buffer Dest { uint dest[]; };      // per b row: a row or kNone
layout(std430, binding = 7) buffer Flags { uint flags[]; };    // per b row: 1 = new
layout(std430, binding = 8) readonly buffer Prefix { uint prefix[]; };
layout(std430, binding = 9) buffer UCoords { ivec4 u_coords[]; };
layout(std430, binding = 10) buffer UFeats { vec4 u_feats[]; };
layout(std430, binding = 11) buffer Counts { uint counts[]; };
layout(push_constant) uniform Push {
  uint c4;
  uint a_mask;         // a's table slots - 1
  uint a_count, a_capacity;
  uint b_count, b_capacity;
  uint new_total;      // counts[] slot: new rows (scan total)
  uint u_count, u_capacity;
  uint overflow;       // counts[] slot: b rows dropped because the union is full
} p;

uint find_a(ivec3 c) {
  if (!coord_in_key_range(c)) return kNone;
  const uint64_t key = pack_key(c);
  uint s = hash_home(key, p.a_mask);
  for (uint probe = 0; probe < kMaxProbes; ++probe) {
    const uint64_t k = a_keys[s];
    if (k == key) return a_rows[s];
    if (k == kEmptyKey) return kNone;
    s = (s + 1u) & p.a_mask;
  }
  return kNone;
}

void main() {
  const uint i = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  const uint na = min(counts[p.a_count], min(p.a_capacity, p.u_capacity));
  const uint nb = min(counts[p.b_count], p.b_capacity);
  if (MODE == 4) {
    if (i == 0) {
      const uint room = p.u_capacity - na;
      const uint added = min(counts[p.new_total], room);
      counts[p.u_count] = na + added;
      counts[p.overflow] += counts[p.new_total] - added;
    }
    return;
  }
  if (MODE == 2) {
    if (i >= na) return;
    u_coords[i] = a_coords[i];
    for (uint c = 0; c < p.c4; ++c) u_feats[i * p.c4 + c] = a_feats[i * p.c4 + c];
    return;
  }
  if (i >= nb) return;
  if (MODE == 0) {
    const uint r = find_a(b_coords[i].xyz);
    dest[i] = (r != kNone && r < na) ? r : kNone;
    flags[i] = dest[i] == kNone ? 1u : 0u;
  } else if (MODE == 1) {
    if (flags[i] == 0u) return;
    const uint row = na + prefix[i];
    if (row >= p.u_capacity) return;
    dest[i] = row;
    u_coords[row] = b_coords[i];
  } else if (MODE == 3) {
    const uint d = dest[i];
    if (d == kNone || d >= p.u_capacity) return;
    const bool fresh = flags[i] != 0u;
    for (uint c = 0; c < p.c4; ++c) {
      const vec4 v = b_feats[i * p.c4 + c];
      u_feats[d * p.c4 + c] = fresh ? v : u_feats[d * p.c4 + c] + v;
    }
  }
}
