#version 450
// Writes vkCmdDispatchIndirect group counts from device-side counters:
//   args[e] = (ceil(min(counts[count_index + e], capacity) / items_per_group), 1, groups_z)
// for e < entries (one invocation each), so work sized on the device (voxels, pairs, the rows
// of each kernel offset) is dispatched without a read-back.
layout(local_size_x = 32) in;
layout(std430, binding = 0) readonly buffer Counts { uint counts[]; };
layout(std430, binding = 1) writeonly buffer Args { uint args[]; };
layout(push_constant) uniform Push {
  uint count_index;
  uint items_per_group;
  uint capacity;
  uint max_groups_x;  // fold into y beyond this (shaders index gid.x + gid.y * num_groups.x * local)
  uint groups_z;      // fixed third dimension (e.g. output-channel blocks)
  uint entries;       // argument triples written (consecutive counters)
} p;
void main() {
  const uint e = gl_GlobalInvocationID.x;
  if (e >= p.entries) return;
  const uint n = min(counts[p.count_index + e], p.capacity);
  uint groups = (n + p.items_per_group - 1) / p.items_per_group;
  uint y = 1;
  if (groups > p.max_groups_x) {
    y = (groups + p.max_groups_x - 1) / p.max_groups_x;
    groups = (groups + y - 1) / y;
  }
  args[3 * e] = groups;
  args[3 * e + 1] = groups == 0 ? 0 : y;
  args[3 * e + 2] = p.groups_z;
}
