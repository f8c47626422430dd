// Voxel sets on the device: a fixed-capacity open-addressing hash of integer coordinates
// (64-bit keys, compare-and-swap inserts) mapping voxels to rows.
//
// Two uses, both deterministic whatever the thread interleaving:
//  - voxelize points (persistent across frames): each frame's points are inserted; a voxel's
//    representative is its first point in arrival order (the global point index is kept with
//    atomicMin), and new voxels get rows appended after the existing ones in first-occurrence
//    order. Voxel features are the representative's xyz.
//  - strided coordinate sets (rebuilt per frame): floor(c / step) * step of every input row,
//    rows in the order of their first input row (MinkowskiEngine's strided maps).
// Capacity: when rows are full, further new voxels are dropped and counted; when a probe
// sequence finds no free slot, the point or row is dropped and counted. Nothing grows.
#pragma once

#include <array>
#include <vector>
#include <cstdint>

#include "embodied/core/status.h"
#include "embodied/vk/graph.h"

namespace ep::ops {

// One hash table: keys (uint64), per-slot minimum index, per-slot row.
struct VoxelTable {
  uint32_t slots = 0;  // a power of two
  vk::View keys, vals, rows;
  static uint64_t key_bytes(uint32_t slots) { return uint64_t(slots) * 8; }
  static uint64_t word_bytes(uint32_t slots) { return uint64_t(slots) * 4; }
};

// Smallest power of two >= 2 * (rows + inserts per frame): a frame may insert keys of voxels
// that end up dropped because rows are full, so the table holds rows + one frame's inserts and
// stays at most half full until the rows are full (no voxel is lost to a full table before).
uint32_t voxel_table_slots(uint32_t row_capacity, uint32_t inserts_per_frame);

// Marks every slot empty (call once at start-up for persistent tables, per frame otherwise).
void record_voxel_table_clear(vk::GraphBuilder& g, const VoxelTable& t);

// Device counters the voxel ops read and write (indices into a uint32 counts tensor).
struct VoxelCounters {
  uint32_t in_count = 0;     // points (or input rows) this frame
  uint32_t rows = 0;         // rows of the output set
  uint32_t new_total = 0;    // scratch: new voxels this frame
  uint32_t point_base = 0;   // points seen in earlier frames (voxelize only)
  uint32_t overflow = 0;     // dropped points / voxels
};

// Per-call scratch: slot per input, first-occurrence flags, their prefix sums, scan blocks.
struct VoxelScratch {
  vk::View slots, flags, prefix, scan_blocks;
  static uint64_t bytes_each(uint32_t input_capacity) { return uint64_t(input_capacity) * 4; }
};

struct VoxelizeParams {
  float voxel_size = 0.01f;                 // metres
  std::array<float, 3> origin = {0, 0, 0};  // subtracted before dividing
  bool clamp = false;                       // clamp coordinates into [lo, hi]
  std::array<int32_t, 3> clamp_lo = {0, 0, 0}, clamp_hi = {0, 0, 0};
  uint32_t point_capacity = 0;              // points per frame
  uint32_t row_capacity = 0;                // voxels in the set
};

// points: vec4 [point_capacity] (xyz; a point whose w is not 0 is skipped: the rolling map marks
// those it would evict, ops/voxel_evict.h); coords_out: ivec4 rows; feats_out: vec4 rows.
Status record_voxelize(vk::GraphBuilder& g, const VoxelizeParams& p, vk::View points, const VoxelTable& table,
                       const VoxelScratch& scratch, vk::View coords_out, vk::View feats_out, vk::View counts,
                       const VoxelCounters& c);

struct StridedSetParams {
  uint32_t step = 2;            // output stride / input units, e.g. 2t for a stride-2 op at stride t
  uint32_t input_capacity = 0;
  uint32_t row_capacity = 0;
};

// Rebuilds the strided set of coords_in (clears `table` first).
Status record_strided_set(vk::GraphBuilder& g, const StridedSetParams& p, vk::View coords_in, const VoxelTable& table,
                          const VoxelScratch& scratch, vk::View coords_out, vk::View counts, const VoxelCounters& c);

// CPU references: same semantics, appending to `coords`/`feats`, returning dropped counts.
struct VoxelSetReference {
  std::vector<std::array<int32_t, 3>> coords;
  std::vector<std::array<float, 3>> feats;
};
uint32_t voxelize_reference(const VoxelizeParams& p, const float* points_xyz4, uint32_t n, VoxelSetReference* set);
void strided_set_reference(uint32_t step, const std::vector<std::array<int32_t, 3>>& in,
                           std::vector<std::array<int32_t, 3>>* out);

}  // namespace ep::ops

namespace ep::ops {

// A table for a set whose rows were produced by other ops (distinct coordinates): clears the
// table and inserts row i's coordinate with rows[slot] = i. Dropped rows (full table) are
// counted in counts[overflow_index].
Status record_index_rows(vk::GraphBuilder& g, vk::View coords, uint32_t capacity, const VoxelTable& table,
                         vk::View counts, uint32_t count_index, uint32_t overflow_index);

}  // namespace ep::ops
