#version 450
// Image features of sparse voxels from a window of views (EmbodiedScan's isomorphic fusion):
// each voxel's min corner (int coord * voxel size), or with CENTRES a given point (the
// occupancy grid's cell centres, float xyz in the coords binding), is projected into a view,
// sampled with
// nearest grid_sample (align_corners = true, zero padding) on the view's level map, and summed;
// strictly valid views (0 < u < 480, 0 < v < 480, depth > 0) are counted. The sum includes
// views whose rounded index lands inside the map although the point is invalid (the official
// quirk); the fused feature is sum / count, 0 when the count is 0.
//
// One dispatch per window slot (the slot's maps are one binding). Per-frame parameters come
// from a block the host writes before each submit (params[]): the new view's slot, the evicted
// slot, the entry holding the evicted view's projection, and per slot an active flag, its
// projection and scale factors. Rows below counts[old_rows] existed before this frame; with
// FRESH the rows new this frame are those flagged in fresh[] instead (a set whose rows were
// carried over in another order, ops/row_carry.h).
//   MODE 0: a view left the window: clear the old rows' sums and counts (in the evicted slot's
//           dispatch). Subtracting its samples would round differently from summing the views
//           that remain; clearing and re-adding keeps the sums bit-equal to a rebuild from the
//           window (the full recompute), whatever order the views arrived in.
//   MODE 1: add the new view to the old rows, and every active view to the new rows and, on a
//           frame whose view left the window, to every row (slot order, as a rebuild adds them)
//   MODE 2: fused[r] = [sparse[r], count > 0 ? sum / count : 0] (channel concatenation)
//   MODE 3: fused[ch][r] = count > 0 ? sum / count : 0, channel planes of `capacity` rows (the
//           image channels of a dense C4 volume whose cells are the rows)
#ifndef EXACT_F64
#define EXACT_F64 1
#endif
layout(local_size_x = 64) in;
layout(constant_id = 0) const uint MODE = 1;
layout(constant_id = 1) const uint CENTRES = 0;
layout(constant_id = 2) const uint FRESH = 0;

layout(std430, binding = 0) readonly buffer Coords { ivec4 coords[]; };
layout(std430, binding = 1) readonly buffer Map { vec4 map[]; };        // this slot: [C4][H][W]
layout(std430, binding = 2) buffer Sums { vec4 sums[]; };               // [rows][C4]
layout(std430, binding = 3) buffer Views { uint views[]; };             // [rows] valid-view counts
layout(std430, binding = 4) readonly buffer Params { uint params[]; };
layout(std430, binding = 5) readonly buffer Sparse { vec4 sparse[]; };  // MODE 2: [rows][C4s]
layout(std430, binding = 6) writeonly buffer Fused { vec4 fused[]; };   // MODE 2: [rows][C4s + C4]
layout(std430, binding = 7) readonly buffer Counts { uint counts[]; };
layout(std430, binding = 8) readonly buffer Fresh { uint fresh[]; };    // FRESH: 1 for rows new this frame
layout(push_constant) uniform Push {
  uint c4;            // image channels / 4
  uint map_h, map_w;
  uint slot;          // the window slot this dispatch reads
  uint rows, old_rows;  // counts[] slots
  uint capacity;
  float voxel_size;
  float input_size;   // 480
  uint c4_sparse;     // MODE 2
} p;

const uint kNone = 0xFFFFFFFFu;
const uint kHeader = 4, kSlotWords = 20;  // per slot: active, proj[16], scale_x, scale_y, pad

float f(uint i) { return uintBitsToFloat(params[i]); }

float div(float a, float b) {
#if EXACT_F64
  return float(double(a) / double(b));  // correctly rounded, as torch's float32 division
#else
  return a / b;
#endif
}

// Adds (sign = 1) or subtracts (sign = -1) the sample of row r in this slot's map, projected
// with parameter entry `entry` (the slot's own, or the evicted view's: its slot already holds
// the new view's parameters when the frame is submitted).
void accumulate(uint r, float sign, uint entry) {
  const uint base = kHeader + entry * kSlotWords;
  const ivec3 c = coords[r].xyz;
  precise vec3 pt = CENTRES != 0 ? intBitsToFloat(c) : vec3(c) * p.voxel_size;
  float proj[3];
  for (uint i = 0; i < 3; ++i) {
    const uint m = base + 1 + i * 4;
    precise float s = f(m) * pt.x + f(m + 1) * pt.y;
    s = s + f(m + 2) * pt.z;
    s = s + f(m + 3);
    proj[i] = s;
  }
  const float depth = proj[2];
  const float w = max(depth, 1e-3);
  precise float u = div(proj[0], w) * f(base + 17);
  precise float v = div(proj[1], w) * f(base + 18);
  const bool valid = u > 0.0 && u < p.input_size && v > 0.0 && v < p.input_size && depth > 0.0;
  precise float gx = div(u, p.input_size) * 2.0 - 1.0;
  precise float gy = div(v, p.input_size) * 2.0 - 1.0;
  precise float fx = ((gx + 1.0) / 2.0) * float(p.map_w - 1);
  precise float fy = ((gy + 1.0) / 2.0) * float(p.map_h - 1);
  const float ix = roundEven(fx), iy = roundEven(fy);  // nearbyint, half to even
  if (valid) views[r] = sign > 0.0 ? views[r] + 1u : views[r] - 1u;
  if (ix < 0.0 || iy < 0.0 || ix >= float(p.map_w) || iy >= float(p.map_h)) return;
  const uint pix = uint(iy) * p.map_w + uint(ix), plane = p.map_h * p.map_w;
  for (uint ch = 0; ch < p.c4; ++ch) sums[r * p.c4 + ch] += sign * map[ch * plane + pix];
}

void main() {
  const uint r = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  const uint rows = min(counts[p.rows], p.capacity);
  if (r >= rows) return;
  const uint old_rows = min(counts[p.old_rows], rows);
  if (MODE == 2) {
    const uint n = views[r];
    const uint out_c4 = p.c4_sparse + p.c4;
    for (uint ch = 0; ch < p.c4_sparse; ++ch) fused[r * out_c4 + ch] = sparse[r * p.c4_sparse + ch];
    for (uint ch = 0; ch < p.c4; ++ch) fused[r * out_c4 + p.c4_sparse + ch] = n > 0u ? sums[r * p.c4 + ch] / float(n) : vec4(0.0);
    return;
  }
  if (MODE == 3) {
    const uint n = views[r];
    for (uint ch = 0; ch < p.c4; ++ch) fused[ch * p.capacity + r] = n > 0u ? sums[r * p.c4 + ch] / float(n) : vec4(0.0);
    return;
  }
  const bool slot_active = params[kHeader + p.slot * kSlotWords] != 0u;
  const bool new_row = FRESH != 0 ? fresh[r] != 0u : r >= old_rows;
  const bool view_left = params[1] != kNone;
  if (MODE == 0) {
    if (params[1] != p.slot || new_row) return;
    for (uint ch = 0; ch < p.c4; ++ch) sums[r * p.c4 + ch] = vec4(0.0);
    views[r] = 0u;
  } else {
    const bool is_new_view = params[0] == p.slot;
    if (new_row || view_left ? slot_active : is_new_view) accumulate(r, 1.0, p.slot);
  }
}
