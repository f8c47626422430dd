#version 450
// Masked row maximum (the grounding head's contrastive scores and query selection):
//   out[r] = max_{j < length} (x[r * stride + j] * scale + col_mask[j]) + bias + row_mask[r]
// One invocation per row. COL_MASK / ROW_MASK (spec 0, 1): the additive masks (0 or -inf) are
// read; without them they count as 0. A row whose every term is -inf gives -inf.
layout(local_size_x = 64) in;
layout(constant_id = 0) const uint COL_MASK = 0;
layout(constant_id = 1) const uint ROW_MASK = 0;

layout(std430, binding = 0) readonly buffer X { float x[]; };
layout(std430, binding = 1) readonly buffer C { float col_mask[]; };
layout(std430, binding = 2) readonly buffer R { float row_mask[]; };
layout(std430, binding = 3) writeonly buffer O { float o[]; };
layout(push_constant) uniform Push {
  uint rows, len, stride;
  float scale, bias;
} p;

void main() {
  const uint r = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  if (r >= p.rows) return;
  const float neg_inf = uintBitsToFloat(0xff800000u);
  float m = neg_inf;
  const uint base = r * p.stride;
  for (uint j = 0u; j < p.len; ++j) {
    float v = x[base + j] * p.scale;
    if (COL_MASK != 0u) v += col_mask[j];
    m = max(m, v);
  }
  if (m != neg_inf) m += p.bias;
  if (ROW_MASK != 0u) m += row_mask[r];
  o[r] = m;
}
