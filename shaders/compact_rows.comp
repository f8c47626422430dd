#version 450
// Stream compaction of sparse rows: row i with keep[i] = 1 goes to row prefix[i] of the output
// (kept rows stay in their order), coordinates and features; MODE 1 writes the output count
// and, optionally, each kept row's source index.
layout(local_size_x = 64) in;
layout(constant_id = 0) const uint MODE = 0;
layout(std430, binding = 0) readonly buffer Keep { uint keep[]; };
layout(std430, binding = 1) readonly buffer Prefix { uint prefix[]; };
layout(std430, binding = 2) readonly buffer CoordsIn { ivec4 coords_in[]; };
layout(std430, binding = 3) readonly buffer FeatsIn { vec4 feats_in[]; };
layout(std430, binding = 4) writeonly buffer CoordsOut { ivec4 coords_out[]; };
layout(std430, binding = 5) writeonly buffer FeatsOut { vec4 feats_out[]; };
layout(std430, binding = 6) writeonly buffer Source { uint source[]; };
layout(std430, binding = 7) buffer Counts { uint counts[]; };
layout(push_constant) uniform Push {
  uint c4;             // feature vec4s per row (0: coordinates only)
  uint in_count, in_capacity;
  uint kept_total;     // counts[] slot: scan total of keep
  uint out_count, out_capacity;
  uint write_source;
} p;

void main() {
  const uint i = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  if (MODE == 1) {
    if (i == 0) counts[p.out_count] = min(counts[p.kept_total], p.out_capacity);
    return;
  }
  if (i >= min(counts[p.in_count], p.in_capacity) || keep[i] == 0u) return;
  const uint o = prefix[i];
  if (o >= p.out_capacity) return;
  coords_out[o] = coords_in[i];
  for (uint c = 0; c < p.c4; ++c) feats_out[o * p.c4 + c] = feats_in[i * p.c4 + c];
  if (p.write_source != 0) source[o] = i;
}
