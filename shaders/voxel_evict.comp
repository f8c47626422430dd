#version 450
// Eviction from a persistent voxel set (see runtime/ops/voxel_evict.h). One dispatch per MODE:
//   0 flag       keep[i] = 1 when row i's point (its feature xyz) lies within the radius of the
//                camera (every row when the radius is not positive)
//   1 plan       from the scan of keep: the oldest kept rows beyond the room are evicted too;
//                writes the new row count, the evicted counts and the later dispatches' sizes
//                (0 when nothing is evicted: the set is then left as it was)
//   2 move       kept rows to scratch, in their order
//   3 copy back  the scratch rows to the set
//   4 clear      the hash table
//   5 index      every row's coordinate into the table, rows[slot] = row
//   6 cull       this frame's points farther than the radius get w = 1 (the voxelizer skips
//                them), the others w = 0
#extension GL_GOOGLE_include_directive : require
#include "voxel_hash.glsl"

layout(local_size_x = 64) in;
layout(constant_id = 0) const uint MODE = 0;

layout(std430, binding = 0) readonly buffer Frame { vec4 frame; };  // camera xyz, radius (metres)
layout(std430, binding = 1) buffer Coords { ivec4 coords[]; };
layout(std430, binding = 2) buffer Feats { vec4 feats[]; };
layout(std430, binding = 3) buffer Keep { uint keep[]; };
layout(std430, binding = 4) readonly buffer Prefix { uint prefix[]; };
layout(std430, binding = 5) buffer ScratchCoords { ivec4 scratch_coords[]; };
layout(std430, binding = 6) buffer ScratchFeats { vec4 scratch_feats[]; };
layout(std430, binding = 7) buffer Keys { uint64_t keys[]; };
layout(std430, binding = 8) buffer Vals { uint vals[]; };
layout(std430, binding = 9) buffer Rows { uint rows[]; };
layout(std430, binding = 10) buffer Counts { uint counts[]; };
layout(std430, binding = 11) buffer Points { vec4 points[]; };  // MODE 6

layout(push_constant) uniform Push {
  uint row_capacity;
  uint room;           // rows the set may keep (its capacity less one frame of new voxels)
  uint table_mask;     // slots - 1
  uint rows_count;     // counts[] slot: rows of the set
  uint kept_total;     // counts[] slot: scan total of keep
  uint before;         // counts[] slot: rows before this eviction
  uint oldest;         // counts[] slot: kept rows evicted for room (the oldest)
  uint evicted;        // counts[] slot: rows evicted by this call
  uint evicted_total;  // counts[] slot: rows evicted so far
  uint move_rows;      // counts[] slots: the sizes of MODEs 2, 3 / 5 and 4
  uint new_rows;
  uint table_slots;
  uint overflow;       // counts[] slot: rows the rebuilt table could not take (not expected)
  uint points_count;   // counts[] slot: this frame's points (MODE 6)
  uint point_capacity;
} p;

bool within_radius(vec3 pt) {
  const float radius = frame.w;
  precise vec3 d = pt - frame.xyz;
  precise float d2 = d.x * d.x + d.y * d.y;
  d2 = d2 + d.z * d.z;
  return radius <= 0.0 || d2 <= radius * radius;
}

uint item() { return gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x; }

void main() {
  const uint i = item();
  if (MODE == 1) {
    if (i != 0) return;
    const uint before = min(counts[p.rows_count], p.row_capacity);
    const uint kept = min(counts[p.kept_total], before);
    const uint k = kept > p.room ? kept - p.room : 0u;
    const uint after = kept - k;
    const uint evicted = before - after;
    counts[p.before] = before;
    counts[p.oldest] = k;
    counts[p.evicted] = evicted;
    counts[p.evicted_total] += evicted;
    counts[p.move_rows] = evicted != 0u ? before : 0u;
    counts[p.new_rows] = evicted != 0u ? after : 0u;
    counts[p.table_slots] = evicted != 0u ? p.table_mask + 1u : 0u;
    if (evicted != 0u) counts[p.rows_count] = after;
    return;
  }
  if (MODE == 0) {
    if (i >= min(counts[p.rows_count], p.row_capacity)) return;
    keep[i] = within_radius(feats[i].xyz) ? 1u : 0u;
  } else if (MODE == 6) {
    if (i >= min(counts[p.points_count], p.point_capacity)) return;
    points[i].w = within_radius(points[i].xyz) ? 0.0 : 1.0;
  } else if (MODE == 2) {
    if (i >= counts[p.move_rows] || keep[i] == 0u) return;
    const uint k = counts[p.oldest];
    if (prefix[i] < k) return;
    const uint row = prefix[i] - k;
    scratch_coords[row] = coords[i];
    scratch_feats[row] = feats[i];
  } else if (MODE == 3) {
    if (i >= counts[p.new_rows]) return;
    coords[i] = scratch_coords[i];
    feats[i] = scratch_feats[i];
  } else if (MODE == 4) {
    if (i >= counts[p.table_slots]) return;
    keys[i] = kEmptyKey;
    vals[i] = kNone;
    rows[i] = kNone;
  } else if (MODE == 5) {
    if (i >= counts[p.new_rows]) return;
    const uint64_t key = pack_key(coords[i].xyz);
    uint s = hash_home(key, p.table_mask);
    for (uint probe = 0; probe < kMaxProbes; ++probe) {
      const uint64_t prev = atomicCompSwap(keys[s], kEmptyKey, key);
      if (prev == kEmptyKey || prev == key) {
        rows[s] = i;
        return;
      }
      s = (s + 1u) & p.table_mask;
    }
    atomicAdd(counts[p.overflow], 1u);
  }
}
