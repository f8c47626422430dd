#version 450
// Elementwise family: out = act(a OP b) over vec4s; unary ops ignore b.
// OP (spec 0): 0 = a, 1 = a + b, 2 = a * b, 3 = a * scale + shift (per-channel vec4 rows in b).
// ACT (spec 1): see activation.glsl.
#extension GL_GOOGLE_include_directive : require
#include "activation.glsl"

layout(local_size_x = 64) in;
layout(constant_id = 0) const uint OP = 0;
layout(constant_id = 1) const uint ACT = 0;

layout(std430, binding = 0) readonly buffer A { vec4 a[]; };
layout(std430, binding = 1) readonly buffer B { vec4 b[]; };
layout(std430, binding = 2) writeonly buffer O { vec4 o[]; };
layout(push_constant) uniform Push {
  uint count;      // vec4s
  uint b_period;   // OP 3: vec4s of channels per row (b holds scale[b_period], shift[b_period])
} p;

void main() {
  uint i = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  if (i >= p.count) return;
  vec4 x = a[i];
  if (OP == 1) x += b[i];
  else if (OP == 2) x *= b[i];
  else if (OP == 3) {
    uint c = i % p.b_period;
    x = x * b[c] + b[p.b_period + c];
  }
  o[i] = ep_activate4(x, ACT);
}
