#version 450
// Softmax over rows: one invocation per row, three passes (max, sum, write) that recompute
// v = x * scale + mask instead of storing it, so out may be in itself.
// MASK (spec 0): add mask[row % mask_rows][j].
// SUBGROUP (the `gpu` kernel profile's subgroup reductions): one subgroup per row, its lanes
// striding over the row, the max and the sum reduced with subgroupMax / subgroupAdd.
#ifdef SUBGROUP
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_arithmetic : require
#endif

layout(local_size_x = 64) in;
layout(constant_id = 0) const uint MASK = 0;

layout(std430, binding = 0) readonly buffer X { float x[]; };
layout(std430, binding = 1) readonly buffer M { float mask[]; };
layout(std430, binding = 2) writeonly buffer O { float o[]; };
layout(push_constant) uniform Push {
  uint rows, len, stride;
  float scale;
  uint mask_rows;
  uint unused;
} p;

float value(uint base, uint mbase, uint j) {
  float v = x[base + j] * p.scale;
  if (MASK == 1u) v += mask[mbase + j];
  return v;
}

#ifdef SUBGROUP
void main() {
  // Rows per workgroup: its subgroups. The whole subgroup leaves together (r is uniform in it).
  const uint group = gl_WorkGroupID.x + gl_WorkGroupID.y * gl_NumWorkGroups.x;
  const uint r = group * gl_NumSubgroups + gl_SubgroupID;
  if (r >= p.rows) return;
  const uint lane = gl_SubgroupInvocationID, lanes = gl_SubgroupSize;
  const uint base = r * p.stride, mbase = (r % p.mask_rows) * p.len;
  const float neg_inf = uintBitsToFloat(0xff800000u);
  float m = neg_inf;
  for (uint j = lane; j < p.len; j += lanes) m = max(m, value(base, mbase, j));
  m = subgroupMax(m);
  if (m == neg_inf) {
    for (uint j = lane; j < p.len; j += lanes) o[base + j] = 0.0;
    return;
  }
  float s = 0.0;
  for (uint j = lane; j < p.len; j += lanes) s += exp(value(base, mbase, j) - m);
  const float inv = 1.0 / subgroupAdd(s);
  for (uint j = lane; j < p.len; j += lanes) o[base + j] = exp(value(base, mbase, j) - m) * inv;
}
#else
void main() {
  uint r = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  if (r >= p.rows) return;
  uint base = r * p.stride;
  uint mbase = (r % p.mask_rows) * p.len;
  float neg_inf = uintBitsToFloat(0xff800000u);
  float m = neg_inf;
  for (uint j = 0u; j < p.len; ++j) m = max(m, value(base, mbase, j));
  if (m == neg_inf) {  // every position masked: zeros rather than 0/0
    for (uint j = 0u; j < p.len; ++j) o[base + j] = 0.0;
    return;
  }
  float s = 0.0;
  for (uint j = 0u; j < p.len; ++j) s += exp(value(base, mbase, j) - m);
  float inv = 1.0 / s;
  for (uint j = 0u; j < p.len; ++j) o[base + j] = exp(value(base, mbase, j) - m) * inv;
}
#endif
