#version 450
// Exclusive prefix sum of uint32 values, in three passes over blocks of 1024 elements:
//   MODE 0: per-block totals          MODE 1: scan of the block totals (one workgroup), grand
//   total written to counts[total]    MODE 2: per-block scan plus the block's offset.
// The element count is read on the device (counts[count_index]), so one recorded sequence
// serves every frame; elements past it read as 0 and are not written.
layout(local_size_x = 256) in;
layout(constant_id = 0) const uint MODE = 0;

layout(std430, binding = 0) readonly buffer Values { uint values[]; };
layout(std430, binding = 1) buffer Blocks { uint blocks[]; };
layout(std430, binding = 2) writeonly buffer Out { uint out_values[]; };
layout(std430, binding = 3) buffer Counts { uint counts[]; };
layout(push_constant) uniform Push {
  uint count_index;   // counts[] slot holding the element count
  uint total_index;   // counts[] slot receiving the sum (MODE 1)
  uint block_count;   // blocks the capacity spans
  uint capacity;
} p;

shared uint partial[256];

uint element_count() { return min(counts[p.count_index], p.capacity); }

// Exclusive scan of partial[] in place (Hillis-Steele on 256 values); returns the total.
uint scan_shared(uint mine) {
  const uint t = gl_LocalInvocationID.x;
  partial[t] = mine;
  barrier();
  for (uint d = 1; d < 256; d <<= 1) {
    const uint add = t >= d ? partial[t - d] : 0;
    barrier();
    partial[t] += add;
    barrier();
  }
  const uint total = partial[255];
  const uint exclusive = partial[t] - mine;
  barrier();
  partial[t] = exclusive;
  barrier();
  return total;
}

void main() {
  const uint t = gl_LocalInvocationID.x;
  if (MODE == 0) {
    const uint n = element_count();
    const uint base = gl_WorkGroupID.x * 1024 + t * 4;
    uint s = 0;
    for (uint i = 0; i < 4; ++i) s += base + i < n ? values[base + i] : 0;
    const uint total = scan_shared(s);
    if (t == 0) blocks[gl_WorkGroupID.x] = total;
  } else if (MODE == 1) {
    // One workgroup walks the block totals 256 at a time, carrying the running sum.
    uint carry = 0;
    for (uint first = 0; first < p.block_count; first += 256) {
      const uint i = first + t;
      const uint v = i < p.block_count ? blocks[i] : 0;
      const uint total = scan_shared(v);
      if (i < p.block_count) blocks[i] = carry + partial[t];
      carry += total;
      barrier();
    }
    if (t == 0) counts[p.total_index] = carry;
  } else {
    const uint n = element_count();
    const uint base = gl_WorkGroupID.x * 1024 + t * 4;
    uint v[4];
    uint s = 0;
    for (uint i = 0; i < 4; ++i) {
      v[i] = base + i < n ? values[base + i] : 0;
      s += v[i];
    }
    scan_shared(s);
    uint run = blocks[gl_WorkGroupID.x] + partial[t];
    for (uint i = 0; i < 4; ++i) {
      if (base + i < n) out_values[base + i] = run;
      run += v[i];
    }
  }
}
