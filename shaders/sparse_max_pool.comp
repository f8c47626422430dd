#version 450
// Sparse max pooling over a kernel map (MinkowskiMaxPooling, kernel 2 stride 2 in the backbone):
// out[o] = channel-wise max of in[nbr[o][k]] over the neighbours present (0 when none).
layout(local_size_x = 64) in;
layout(constant_id = 0) const uint K = 8;
layout(std430, binding = 0) readonly buffer Input { vec4 x[]; };
layout(std430, binding = 1) readonly buffer Nbr { uint nbr[]; };
layout(std430, binding = 2) writeonly buffer Output { vec4 y[]; };
layout(std430, binding = 3) readonly buffer Counts { uint counts[]; };
layout(push_constant) uniform Push {
  uint c4;
  uint count_index;
  uint capacity;
} p;

void main() {
  const uint o = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  if (o >= min(counts[p.count_index], p.capacity)) return;
  for (uint c = 0; c < p.c4; ++c) {
    vec4 m = vec4(0.0);
    bool any = false;
    for (uint k = 0; k < K; ++k) {
      const uint src = nbr[o * K + k];
      if (src == 0xFFFFFFFFu) continue;
      const vec4 v = x[src * p.c4 + c];
      m = any ? max(m, v) : v;
      any = true;
    }
    y[o * p.c4 + c] = m;
  }
}
