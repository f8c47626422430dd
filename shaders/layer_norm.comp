#version 450
// LayerNorm over rows: one invocation per row, vec4 passes for the mean, the (biased) variance
// around it, and the normalised output; out may be in itself. The mean sums x - x[0], which
// keeps its rounding small when the row's mean is large against its spread.

layout(local_size_x = 64) in;

layout(std430, binding = 0) readonly buffer X { vec4 x[]; };
layout(std430, binding = 1) readonly buffer P { vec4 params[]; };  // weight[C / 4], then bias[C / 4]
layout(std430, binding = 2) writeonly buffer O { vec4 o[]; };
layout(push_constant) uniform Push {
  uint rows, c4, stride4;
  float eps;
} p;

void main() {
  uint r = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  if (r >= p.rows) return;
  uint base = r * p.stride4;
  float shift = x[base].x;
  vec4 s = vec4(0.0);
  for (uint i = 0u; i < p.c4; ++i) s += x[base + i] - shift;
  float n = float(p.c4 * 4u);
  float mean = shift + (s.x + s.y + s.z + s.w) / n;
  vec4 q = vec4(0.0);
  for (uint i = 0u; i < p.c4; ++i) {
    vec4 d = x[base + i] - mean;
    q += d * d;
  }
  float inv = inversesqrt((q.x + q.y + q.z + q.w) / n + p.eps);
  for (uint i = 0u; i < p.c4; ++i) o[base + i] = (x[base + i] - mean) * inv * params[i] + params[p.c4 + i];
}
