// Eviction from a persistent voxel set (ops/voxel_hash.h), the rolling map's removal step, on
// the device: rows whose point (the representative's xyz, the row's feature) lies farther than
// a radius from the camera are evicted; then, while more rows remain than the room the set must
// keep for one more frame, the oldest remaining rows (the lowest, rows are in arrival order).
// The kept rows stay in their order, moved down over the evicted ones, and the hash table is
// rebuilt for them, so later frames insert into the set as if the evicted voxels had never
// come. A call that evicts nothing leaves the set exactly as it was (its later dispatches are
// empty). Per-frame values (camera, radius) come from a small block the host writes.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/ops/voxel_hash.h"
#include "embodied/vk/graph.h"

namespace ep::ops {

struct VoxelEvictParams {
  uint32_t row_capacity = 0;  // rows of the set
  uint32_t room = 0;          // rows kept at most: the capacity less one frame of new voxels
};

// Device counters (indices into the uint32 counts tensor); `rows` is the set's row count,
// `evicted_total` accumulates over calls, the others are written by each call.
struct VoxelEvictCounters {
  uint32_t rows = 0;
  uint32_t evicted = 0;        // this call
  uint32_t evicted_total = 0;  // since start-up
  uint32_t overflow = 0;       // rows the rebuilt table could not take (added to)
  uint32_t scratch = 0;        // first of kVoxelEvictScratchCounters scratch slots
};
constexpr uint32_t kVoxelEvictScratchCounters = 6;

// keep / prefix: a word per row; scan_blocks: prefix_scan_scratch_bytes(row_capacity); coords /
// feats: a row capacity of ivec4 / vec4 rows each.
struct VoxelEvictScratch {
  vk::View keep, prefix, scan_blocks, coords, feats;
};

// The block `frame` the host writes per frame: camera centre xyz, radius in metres (<= 0: no
// distance rule).
constexpr uint64_t kVoxelEvictFrameBytes = 16;

Status record_voxel_evict(vk::GraphBuilder& g, const VoxelEvictParams& p, vk::View frame, const VoxelTable& table,
                          vk::View coords, vk::View feats, const VoxelEvictScratch& scratch, vk::View counts,
                          const VoxelEvictCounters& c);

// Marks the frame's points (vec4 rows, counts[points_count] of them) farther than the radius
// with w = 1, the others w = 0: record_voxelize skips the marked ones, so the map never takes
// what it would evict at once.
Status record_voxel_cull_points(vk::GraphBuilder& g, vk::View frame, vk::View points, uint32_t point_capacity,
                                vk::View counts, uint32_t points_count);

// CPU reference on a set of rows (VoxelSetReference: coords and representative points in
// order): removes what the op evicts, returns how many.
uint32_t voxel_evict_reference(const std::array<float, 3>& camera, float radius, uint32_t room, VoxelSetReference* set);
void voxel_cull_points_reference(const std::array<float, 3>& camera, float radius, float* points_xyz4, uint32_t n);

}  // namespace ep::ops
