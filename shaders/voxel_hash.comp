#version 450
// The voxel hash op family (see runtime/ops/voxel_hash.h). One dispatch per MODE:
//   0 insert points   key = floor(fl((p - origin) / voxel)) clamped; vals = min global index
//                     (a point whose w is not 0 is skipped)
//   1 insert coords   key = floor(c / step) * step of input rows;     vals = min input row
//   2 flag points     1 where the point is its new voxel's first occurrence
//   3 flag coords     1 where the input row is its output voxel's first occurrence
//   4 assign points   new rows appended in first-occurrence order (row = base + prefix)
//   5 assign coords   likewise for strided coordinate sets
//   6 finalize        row count, point base and overflow counters
//   7 index rows      inserts every row's (distinct) coordinate, rows[slot] = row: a table for
//                     a set built by other ops (generated children, pruned rows)
// Everything that varies per frame is a counter on the device.
#extension GL_GOOGLE_include_directive : require
#include "voxel_hash.glsl"
#ifndef EXACT_F64
#define EXACT_F64 1
#endif

layout(local_size_x = 64) in;
layout(constant_id = 0) const uint MODE = 0;

layout(std430, binding = 0) readonly buffer Points { vec4 points[]; };
layout(std430, binding = 1) readonly buffer CoordsIn { ivec4 coords_in[]; };
layout(std430, binding = 2) buffer Keys { uint64_t keys[]; };
layout(std430, binding = 3) buffer Vals { uint vals[]; };
layout(std430, binding = 4) buffer Rows { uint rows[]; };
layout(std430, binding = 5) buffer Slots { uint slots[]; };
layout(std430, binding = 6) buffer Flags { uint flags[]; };
layout(std430, binding = 7) readonly buffer Prefix { uint prefix[]; };
layout(std430, binding = 8) writeonly buffer CoordsOut { ivec4 coords_out[]; };
layout(std430, binding = 9) writeonly buffer FeatsOut { vec4 feats_out[]; };
layout(std430, binding = 10) buffer Counts { uint counts[]; };

layout(push_constant) uniform Push {
  vec4 origin_voxel;     // xyz: origin subtracted from points, w: voxel size (metres)
  ivec4 clamp_lo;        // xyz; w = 1 to clamp points' coordinates into [lo, hi]
  ivec4 clamp_hi;
  uint table_mask;       // slots - 1
  uint step;             // MODE 1/3/5: output stride in input units
  uint input_capacity;   // points or input rows
  uint row_capacity;     // output rows
  uint in_count;         // counts[] slot: points or input rows this frame
  uint rows_count;       // counts[] slot: output rows (existing before, updated by finalize)
  uint new_total;        // counts[] slot: prefix-scan total of the flags
  uint point_base;       // counts[] slot: global index of this frame's first point
  uint overflow;         // counts[] slot: voxels dropped (table or rows full)
  uint reset_rows;       // finalize: 1 when the output set is rebuilt from scratch
  float inv_voxel;       // RN(1 / voxel), computed on the host (GLSL division may be inexact)
} p;

uint item() { return gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x; }

// x / v rounded as a float32 division on the CPU rounds it, so voxel boundaries fall exactly
// where the reference has them: in float64 then rounded to float32, which is exact for float
// operands (53 >= 2 * 24 + 2 bits, so the double rounding is innocuous). Without float64 the
// float32 path may differ by one ulp at exact boundaries (GLSL division is not correctly
// rounded, and fma() may be split into a multiply and an add).
float divide_exact(float x, float v) {
#if EXACT_F64
  return float(double(x) / double(v));
#else
  return x * p.inv_voxel;
#endif
}

uint insert(uint64_t key) {
  uint s = hash_home(key, p.table_mask);
  for (uint probe = 0; probe < kMaxProbes; ++probe) {
    const uint64_t prev = atomicCompSwap(keys[s], kEmptyKey, key);
    if (prev == kEmptyKey || prev == key) return s;
    s = (s + 1u) & p.table_mask;
  }
  return kNone;
}

ivec3 point_coord(vec3 pt) {
  const float v = p.origin_voxel.w;
  precise vec3 d = pt - p.origin_voxel.xyz;
  ivec3 c = ivec3(floor(vec3(divide_exact(d.x, v), divide_exact(d.y, v), divide_exact(d.z, v))));
  if (p.clamp_lo.w != 0) c = clamp(c, p.clamp_lo.xyz, p.clamp_hi.xyz);
  return c;
}

void main() {
  const uint i = item();
  if (MODE == 6) {
    if (i != 0) return;
    const uint before = p.reset_rows != 0 ? 0u : counts[p.rows_count];
    const uint total = counts[p.new_total];
    const uint room = p.row_capacity - min(before, p.row_capacity);
    counts[p.rows_count] = before + min(total, room);
    counts[p.overflow] += total - min(total, room);
    if (p.point_base != kNone) counts[p.point_base] += min(counts[p.in_count], p.input_capacity);
    return;
  }
  const uint n = min(counts[p.in_count], p.input_capacity);
  if (i >= n) return;
  if (MODE == 0) {
    if (points[i].w != 0.0) {  // marked: not for this set (ops/voxel_evict.h)
      slots[i] = kNone;
      return;
    }
    const ivec3 c = point_coord(points[i].xyz);
    uint s = kNone;
    if (coord_in_key_range(c)) s = insert(pack_key(c));
    if (s != kNone) atomicMin(vals[s], counts[p.point_base] + i);
    else atomicAdd(counts[p.overflow], 1u);
    slots[i] = s;
  } else if (MODE == 1) {
    const int st = int(p.step);
    const ivec3 c = floor_div3(coords_in[i].xyz, st) * st;
    const uint s = insert(pack_key(c));
    if (s != kNone) atomicMin(vals[s], i);
    else atomicAdd(counts[p.overflow], 1u);
    slots[i] = s;
  } else if (MODE == 2 || MODE == 3) {
    const uint s = slots[i];
    const uint me = MODE == 2 ? counts[p.point_base] + i : i;
    flags[i] = (s != kNone && rows[s] == kNone && vals[s] == me) ? 1u : 0u;
  } else if (MODE == 7) {
    const uint s = insert(pack_key(coords_in[i].xyz));
    if (s != kNone) rows[s] = i;
    else atomicAdd(counts[p.overflow], 1u);
  } else if (MODE == 4 || MODE == 5) {
    if (flags[i] == 0u) return;
    const uint before = (MODE == 5 && p.reset_rows != 0) ? 0u : counts[p.rows_count];
    const uint row = before + prefix[i];
    if (row >= p.row_capacity) return;  // counted by finalize
    const uint s = slots[i];
    rows[s] = row;
    if (MODE == 4) {
      coords_out[row] = ivec4(point_coord(points[i].xyz), 0);
      feats_out[row] = vec4(points[i].xyz, 0.0);
    } else {
      const int st = int(p.step);
      coords_out[row] = ivec4(floor_div3(coords_in[i].xyz, st) * st, 0);
    }
  }
}
