#version 450
// out = lateral + nearest_resize(coarse) on C4 tensors; one invocation per output vec4.
// The source index is floor(dst * scale) with torch's fp32 scale = in / out (from the host):
// fp32 multiplication is correctly rounded in Vulkan, so this reproduces torch exactly.

layout(local_size_x = 64) in;

layout(std430, binding = 0) readonly buffer C { vec4 coarse[]; };
layout(std430, binding = 1) readonly buffer L { vec4 lateral[]; };
layout(std430, binding = 2) writeonly buffer O { vec4 o[]; };
layout(push_constant) uniform Push {
  uint planes;  // N * C / 4
  uint in_h, in_w, out_h, out_w;
  float scale_h, scale_w;
  uint unused;
} p;

void main() {
  uint i = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  if (i >= p.planes * p.out_h * p.out_w) return;
  uint x = i % p.out_w;
  uint t = i / p.out_w;
  uint y = t % p.out_h;
  uint plane = t / p.out_h;
  // precise: keeps the product a separate correctly rounded multiply before floor().
  precise float fy = floor(float(y) * p.scale_h);
  precise float fx = floor(float(x) * p.scale_w);
  uint sy = min(uint(fy), p.in_h - 1u);
  uint sx = min(uint(fx), p.in_w - 1u);
  o[i] = lateral[i] + coarse[(plane * p.in_h + sy) * p.in_w + sx];
}
