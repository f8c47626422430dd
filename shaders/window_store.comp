#version 450
// Stores the newest view's feature map into its window slot: one dispatch per slot (each slot
// is its own binding), which copies only when the per-frame parameters name this slot as the
// new view's (params[0], see ops/view_fusion.h).
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer Src { vec4 src[]; };
layout(std430, binding = 1) writeonly buffer Dst { vec4 dst[]; };
layout(std430, binding = 2) readonly buffer Params { uint params[]; };
layout(push_constant) uniform Push {
  uint slot;
  uint count;  // vec4s
} p;
void main() {
  const uint i = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  if (i >= p.count || params[0] != p.slot) return;
  dst[i] = src[i];
}
