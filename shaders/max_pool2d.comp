#version 450
// Max pooling on C4 tensors: one invocation per output vec4 (4 channels of one pixel).
// The window is clipped to the image, which is what -inf padding gives.

layout(local_size_x = 64) in;

layout(std430, binding = 0) readonly buffer X { vec4 x[]; };
layout(std430, binding = 1) writeonly buffer O { vec4 o[]; };
layout(push_constant) uniform Push {
  uint planes;  // N * C / 4
  uint in_h, in_w, out_h, out_w;
  uint kernel_h, kernel_w, stride_h, stride_w, pad_h, pad_w;
} p;

void main() {
  uint i = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  if (i >= p.planes * p.out_h * p.out_w) return;
  uint ox = i % p.out_w;
  uint t = i / p.out_w;
  uint oy = t % p.out_h;
  uint plane = t / p.out_h;
  int y0 = int(oy * p.stride_h) - int(p.pad_h);
  int x0 = int(ox * p.stride_w) - int(p.pad_w);
  uint ys = uint(max(y0, 0)), ye = uint(min(y0 + int(p.kernel_h), int(p.in_h)));
  uint xs = uint(max(x0, 0)), xe = uint(min(x0 + int(p.kernel_w), int(p.in_w)));
  uint base = plane * p.in_h * p.in_w;
  vec4 m = vec4(uintBitsToFloat(0xff800000u));  // -inf
  for (uint y = ys; y < ye; ++y) {
    uint row = base + y * p.in_w;
    for (uint xx = xs; xx < xe; ++xx) m = max(m, x[row + xx]);
  }
  o[i] = m;
}
