#version 450
// Arithmetic peak probe: independent vec4 FMA chains, no memory traffic in the loop.
layout(local_size_x = 64) in;
layout(std430, binding = 0) buffer Out { vec4 o[]; };
layout(push_constant) uniform Push { uint iterations; } p;
void main() {
  const float f = float(gl_GlobalInvocationID.x) * 1e-7;
  vec4 a0 = vec4(f), a1 = a0 + 1.0, a2 = a0 + 2.0, a3 = a0 + 3.0, a4 = a0 + 4.0, a5 = a0 + 5.0, a6 = a0 + 6.0, a7 = a0 + 7.0;
  const vec4 m = vec4(0.999999), c = vec4(1e-6);
  for (uint i = 0; i < p.iterations; ++i) {
    a0 = a0 * m + c; a1 = a1 * m + c; a2 = a2 * m + c; a3 = a3 * m + c;
    a4 = a4 * m + c; a5 = a5 * m + c; a6 = a6 * m + c; a7 = a7 * m + c;
  }
  o[gl_GlobalInvocationID.x] = a0 + a1 + a2 + a3 + a4 + a5 + a6 + a7;
}
