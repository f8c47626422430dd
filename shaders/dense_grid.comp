#version 450
// Sparse rows <-> the dense C4 volume [C4][X][Y][Z] (ops/dense_grid.h).
//   MODE 0 densify: row r < counts[rows] at coords[r] (multiples of `cell`) writes its C4 feature
//          vec4s to volume[(c4_offset + ch) * cells + cell index]; rows outside the grid skip
//   MODE 1 argmax:  labels[i] = index of the largest of `channels` channels of cell i (first on
//          ties), i < cells
layout(local_size_x = 64) in;
layout(constant_id = 0) const uint MODE = 0;

layout(std430, binding = 0) readonly buffer Coords { ivec4 coords[]; };
layout(std430, binding = 1) readonly buffer Feats { vec4 feats[]; };
layout(std430, binding = 2) buffer Volume { vec4 volume[]; };
layout(std430, binding = 3) writeonly buffer Labels { uint labels[]; };
layout(std430, binding = 4) readonly buffer Counts { uint counts[]; };
layout(push_constant) uniform Push {
  uint c4;          // feature vec4s per row (MODE 0), channels (MODE 1)
  uint capacity;    // rows (MODE 0)
  uint rows;        // counts[] slot (MODE 0)
  int cell;         // coordinate units per cell
  uint x, y, z;
  uint c4_offset;   // first volume plane written (MODE 0)
} p;

void main() {
  const uint i = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  const uint cells = p.x * p.y * p.z;
  if (MODE == 0) {
    const uint n = min(counts[p.rows], p.capacity);
    if (i >= n) return;
    const ivec3 c = coords[i].xyz;
    const ivec3 q = c / p.cell;  // coordinates are non-negative multiples of `cell`
    if (any(lessThan(c, ivec3(0))) || q.x >= int(p.x) || q.y >= int(p.y) || q.z >= int(p.z)) return;
    const uint idx = (uint(q.x) * p.y + uint(q.y)) * p.z + uint(q.z);
    for (uint ch = 0; ch < p.c4; ++ch) volume[(p.c4_offset + ch) * cells + idx] = feats[i * p.c4 + ch];
    return;
  }
  if (i >= cells) return;
  float best = volume[i].x;
  uint arg = 0;
  for (uint ch = 1; ch < p.c4; ++ch) {
    const float v = volume[(ch / 4) * cells + i][ch % 4];
    if (v > best) {
      best = v;
      arg = ch;
    }
  }
  labels[i] = arg;
}
