#version 450
// Top-k row selection on the device, deterministic: keep the k largest scores, ties to the
// lower row, all rows when there are at most k. A radix select finds the k-th largest key in
// four 8-bit passes (MSB first); then rows above it are kept, and of the rows equal to it the
// first (k - above) in row order (prefix scan of the equality flags).
//   MODE 0: reset state and histogram     MODE 1: histogram of the current digit (shift)
//   MODE 2: choose the digit (1 thread)   MODE 3: equality flags      MODE 4: keep flags
layout(local_size_x = 64) in;
layout(constant_id = 0) const uint MODE = 0;

layout(std430, binding = 0) readonly buffer Scores { float scores[]; };
layout(std430, binding = 1) buffer Hist { uint hist[]; };       // 256 bins
layout(std430, binding = 2) buffer State { uint state[]; };     // prefix, mask, remaining, above
layout(std430, binding = 3) buffer Equal { uint equal[]; };
layout(std430, binding = 4) readonly buffer EqualPrefix { uint equal_prefix[]; };
layout(std430, binding = 5) writeonly buffer Keep { uint keep[]; };
layout(std430, binding = 6) readonly buffer Counts { uint counts[]; };
layout(push_constant) uniform Push {
  uint count, capacity;
  uint k;
  uint shift;
} p;

// Order-preserving map of floats to uints (NaN sorts lowest).
uint sort_key(float f) {
  if (isnan(f)) return 0u;
  const uint u = floatBitsToUint(f);
  return (u & 0x80000000u) != 0u ? ~u : (u | 0x80000000u);
}

void main() {
  const uint i = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  const uint n = min(counts[p.count], p.capacity);
  if (MODE == 0) {
    if (i < 256) hist[i] = 0;
    if (i == 0) {
      state[0] = 0; state[1] = 0; state[2] = p.k; state[3] = 0;
    }
    return;
  }
  if (MODE == 2) {
    if (i != 0) return;
    uint remaining = state[2];
    uint above = 0;
    uint chosen = 0;
    for (int b = 255; b >= 0; --b) {
      const uint h = hist[b];
      if (above + h >= remaining) {
        chosen = uint(b);
        break;
      }
      above += h;
    }
    state[0] |= chosen << p.shift;
    state[1] |= 255u << p.shift;
    state[2] = remaining - above;
    state[3] += above;
    for (uint b = 0; b < 256; ++b) hist[b] = 0;
    return;
  }
  if (i >= n) return;
  if (MODE == 1) {
    if (n <= p.k) return;
    const uint key = sort_key(scores[i]);
    if ((key & state[1]) == state[0]) atomicAdd(hist[(key >> p.shift) & 255u], 1u);
  } else if (MODE == 3) {
    equal[i] = (n > p.k && sort_key(scores[i]) == state[0]) ? 1u : 0u;
  } else {
    if (n <= p.k) {
      keep[i] = 1u;
      return;
    }
    const uint key = sort_key(scores[i]);
    keep[i] = (key > state[0] || (key == state[0] && equal_prefix[i] < state[2])) ? 1u : 0u;
  }
}
