#version 450
// Writes vkCmdDispatchIndirect group counts from device-side counters:
//   args[i] = (ceil(min(counts[index_i], cap_i) / items_per_group_i), 1, 1)
// so work sized on the device (voxels, pairs) is dispatched without a read-back.
layout(local_size_x = 1) in;
layout(std430, binding = 0) readonly buffer Counts { uint counts[]; };
layout(std430, binding = 1) writeonly buffer Args { uint args[]; };
layout(push_constant) uniform Push {
  uint count_index;
  uint items_per_group;
  uint capacity;
  uint max_groups_x;  // fold into y beyond this (shaders index gid.x + gid.y * num_groups.x * local)
  uint groups_z;      // fixed third dimension (e.g. output-channel blocks)
} p;
void main() {
  const uint n = min(counts[p.count_index], p.capacity);
  uint groups = (n + p.items_per_group - 1) / p.items_per_group;
  uint y = 1;
  if (groups > p.max_groups_x) {
    y = (groups + p.max_groups_x - 1) / p.max_groups_x;
    groups = (groups + y - 1) / y;
  }
  args[0] = groups;
  args[1] = groups == 0 ? 0 : y;
  args[2] = p.groups_z;
}
