#version 450
// Stores the newest view's feature map into its window slot: one dispatch whatever the window
// length. The window ([slots][count] vec4, ops/view_fusion.h) is one storage texel view (it may
// span more than one storage binding can), so the slot the per-frame parameters name as the new
// view's (params[0]) is chosen on the device; none (kNoSlot) writes nothing.
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer Src { vec4 src[]; };
layout(rgba32f, binding = 1) uniform writeonly imageBuffer window;
layout(std430, binding = 2) readonly buffer Params { uint params[]; };
layout(push_constant) uniform Push {
  uint slots;
  uint count;  // vec4s of one map
} p;
void main() {
  const uint i = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  const uint slot = params[0];
  if (i >= p.count || slot >= p.slots) return;
  imageStore(window, int(slot * p.count + i), src[i]);
}
