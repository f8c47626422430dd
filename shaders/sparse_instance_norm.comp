#version 450
// MinkowskiInstanceNorm over the rows of one sample (rows counted on the device):
//   y = (x - mean) / sqrt(var + eps) * weight + bias, var biased, then an optional activation.
// Deterministic two-level reductions: fixed chunks of CHUNK rows summed in row order, then the
// chunk partials summed in chunk order.
//   MODE 0: chunk sums of x          MODE 1: mean per channel
//   MODE 2: chunk sums of (x-mean)^2 MODE 3: variance per channel   MODE 4: normalise rows
#extension GL_GOOGLE_include_directive : require
#include "activation.glsl"

layout(local_size_x = 64) in;
layout(constant_id = 0) const uint MODE = 0;
layout(constant_id = 1) const uint ACT = 0;
const uint CHUNK = 256;

layout(std430, binding = 0) readonly buffer Input { vec4 x[]; };
layout(std430, binding = 1) buffer Partials { vec4 partials[]; };  // [chunks][C4]
layout(std430, binding = 2) buffer Stats { vec4 stats[]; };        // mean [C4], var [C4]
layout(std430, binding = 3) readonly buffer Affine { vec4 affine[]; };  // weight [C4], bias [C4]
layout(std430, binding = 4) writeonly buffer Output { vec4 y[]; };
layout(std430, binding = 5) readonly buffer Counts { uint counts[]; };
layout(push_constant) uniform Push {
  uint c4;
  uint count_index;
  uint capacity;
  uint chunks;       // ceil(capacity / CHUNK)
  float eps;
} p;

void main() {
  const uint id = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  const uint n = min(counts[p.count_index], p.capacity);
  if (MODE == 0 || MODE == 2) {
    if (id >= p.chunks * p.c4) return;
    const uint chunk = id / p.c4, c = id % p.c4;
    const uint first = chunk * CHUNK, last = min(first + CHUNK, n);
    vec4 s = vec4(0.0);
    if (MODE == 0) {
      for (uint r = first; r < last; ++r) s += x[r * p.c4 + c];
    } else {
      const vec4 m = stats[c];
      for (uint r = first; r < last; ++r) {
        const vec4 d = x[r * p.c4 + c] - m;
        s += d * d;
      }
    }
    partials[chunk * p.c4 + c] = s;
  } else if (MODE == 1 || MODE == 3) {
    if (id >= p.c4) return;
    vec4 s = vec4(0.0);
    for (uint chunk = 0; chunk < p.chunks; ++chunk) s += partials[chunk * p.c4 + id];
    stats[(MODE == 1 ? 0 : p.c4) + id] = n > 0 ? s / float(n) : vec4(0.0);
  } else {
    if (id >= n) return;
    for (uint c = 0; c < p.c4; ++c) {
      const vec4 v = (x[id * p.c4 + c] - stats[c]) * inversesqrt(stats[p.c4 + c] + p.eps);
      y[id * p.c4 + c] = ep_activate4(v * affine[c] + affine[p.c4 + c], ACT);
    }
  }
}
