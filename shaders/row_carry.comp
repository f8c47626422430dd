#version 450
// Carries per-row state over a rebuilt coordinate set (see runtime/ops/row_carry.h): the
// state of the previous frame's rows (vec4 rows and a uint each) moves to the rows of this
// frame's set with the same coordinate; rows without one start at zero and are flagged fresh.
//   MODE 0: scratch state of this frame's rows zeroed, fresh = 1
//   MODE 1: each previous row's state to the scratch row of its coordinate (fresh = 0)
//   MODE 2: the scratch state back, and this frame's coordinates kept for the next frame
//   MODE 3: the previous row count becomes this frame's
#extension GL_GOOGLE_include_directive : require
#include "voxel_hash.glsl"

layout(local_size_x = 64) in;
layout(constant_id = 0) const uint MODE = 0;

layout(std430, binding = 0) readonly buffer Coords { ivec4 coords[]; };     // this frame's rows
layout(std430, binding = 1) readonly buffer Keys { uint64_t keys[]; };      // their table
layout(std430, binding = 2) readonly buffer Rows { uint rows[]; };
layout(std430, binding = 3) buffer PrevCoords { ivec4 prev_coords[]; };     // the previous frame's rows
layout(std430, binding = 4) buffer State { vec4 state[]; };                 // [rows][c4]
layout(std430, binding = 5) buffer Words { uint words[]; };                 // [rows]
layout(std430, binding = 6) buffer ScratchState { vec4 scratch_state[]; };
layout(std430, binding = 7) buffer ScratchWords { uint scratch_words[]; };
layout(std430, binding = 8) writeonly buffer Fresh { uint fresh[]; };
layout(std430, binding = 9) buffer Counts { uint counts[]; };
layout(push_constant) uniform Push {
  uint c4;
  uint capacity;
  uint table_mask;
  uint rows_count;  // counts[] slot: this frame's rows
  uint prev_count;  // counts[] slot: the previous frame's rows
} p;

uint find_row(ivec3 c) {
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
  const uint i = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  const uint n = min(counts[p.rows_count], p.capacity);
  if (MODE == 3) {
    if (i == 0) counts[p.prev_count] = n;
    return;
  }
  if (MODE == 1) {
    if (i >= min(counts[p.prev_count], p.capacity)) return;
    const ivec3 c = prev_coords[i].xyz;
    const uint j = coord_in_key_range(c) ? find_row(c) : kNone;
    if (j == kNone || j >= n) return;
    for (uint ch = 0; ch < p.c4; ++ch) scratch_state[j * p.c4 + ch] = state[i * p.c4 + ch];
    scratch_words[j] = words[i];
    fresh[j] = 0u;
    return;
  }
  if (i >= n) return;
  if (MODE == 0) {
    for (uint ch = 0; ch < p.c4; ++ch) scratch_state[i * p.c4 + ch] = vec4(0.0);
    scratch_words[i] = 0u;
    fresh[i] = 1u;
  } else {
    for (uint ch = 0; ch < p.c4; ++ch) state[i * p.c4 + ch] = scratch_state[i * p.c4 + ch];
    words[i] = scratch_words[i];
    prev_coords[i] = coords[i];
  }
}
