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
// One update dispatch per frame whatever the window length: the window's maps are one texel
// view ([slots][C4][H][W]) and each row loops over the slots in slot order. Per-frame parameters
// come from a block the host writes before each submit (params[]): the new view's slot, the
// evicted slot, the entry holding the evicted view's projection, and per slot an active flag,
// its projection and scale factors. Rows below counts[old_rows] existed before this frame; with
// FRESH the rows new this frame are those flagged in fresh[] instead (a set whose rows were
// carried over in another order, ops/row_carry.h).
//   MODE 1: the frame's update. An old row gains the new view; on a frame whose view left the
//           window it is cleared and every active view re-added in slot order instead (as are
//           the new rows on every frame). Subtracting the leaving view's samples would round
//           differently from summing the views that remain; clearing and re-adding keeps the
//           sums bit-equal to a rebuild from the window (the full recompute), whatever order
//           the views arrived in.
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
layout(binding = 1) uniform samplerBuffer window;                       // [slots][C4][H][W]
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
  uint slots;         // the window length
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

// Adds the sample of row r in the view of window slot `slot` (projected with its parameters).
void accumulate(uint r, uint slot) {
  const uint base = kHeader + slot * kSlotWords;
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
  if (valid) views[r] += 1u;
  if (ix < 0.0 || iy < 0.0 || ix >= float(p.map_w) || iy >= float(p.map_h)) return;
  const uint plane = p.map_h * p.map_w, at = slot * p.c4 * plane + uint(iy) * p.map_w + uint(ix);
  for (uint ch = 0; ch < p.c4; ++ch) sums[r * p.c4 + ch] += texelFetch(window, int(at + ch * plane));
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
  const bool new_row = FRESH != 0 ? fresh[r] != 0u : r >= old_rows;
  const bool view_left = params[1] != kNone;
  if (new_row || view_left) {
    if (!new_row) {
      for (uint ch = 0; ch < p.c4; ++ch) sums[r * p.c4 + ch] = vec4(0.0);
      views[r] = 0u;
    }
    for (uint s = 0; s < p.slots; ++s) {
      if (params[kHeader + s * kSlotWords] != 0u) accumulate(r, s);
    }
  } else if (params[0] < p.slots) {
    accumulate(r, params[0]);
  }
}
