// ops/voxel_evict against its CPU reference over frames of a persistent set: inserts, evictions
// by radius and for room (oldest first), re-insertion of evicted voxels as new rows, counters,
// and a call that evicts nothing leaving the set and its table bit for bit as they were.
#include <gtest/gtest.h>

#include <array>
#include <map>
#include <random>
#include <vector>

#include "embodied/ops/prefix_scan.h"
#include "embodied/ops/voxel_evict.h"
#include "embodied/ops/voxel_hash.h"
#include "support/vk_fixture.h"

namespace ep::ops {
namespace {

constexpr uint32_t kIn = 0, kRows = 1, kNew = 2, kBase = 3, kOverflow = 4, kEvicted = 5, kEvictedTotal = 6,
                   kEvictOverflow = 7, kScratch = 8, kWords = kScratch + kVoxelEvictScratchCounters;

// Points on a lattice of 5 cm cells within +-1 m (voxels repeat across frames), jittered inside
// their 1 cm voxel.
std::vector<float> frame_points(uint32_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> cell(-20, 20);
  std::uniform_real_distribution<float> jitter(0.001f, 0.009f);
  std::vector<float> pts(size_t(n) * 4, 0.f);
  for (uint32_t i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a) pts[i * 4 + a] = float(cell(rng)) * 0.05f + jitter(rng);
  return pts;
}

struct Harness {
  uint32_t point_cap = 0, row_cap = 0;
  vk::TensorId points_in, points_n, frame, counts, coords, feats;
  vk::View cull_points;
  VoxelTable table;
  std::unique_ptr<vk::Graph> graph;
  uint32_t seg_evict = 0, seg_insert = 0;
};

Harness build(uint32_t point_cap, uint32_t row_cap, uint32_t room) {
  Harness h;
  h.point_cap = point_cap;
  h.row_cap = row_cap;
  vk::GraphBuilder g(test::device(), test::kernels());
  h.points_in = g.tensor("points in", uint64_t(point_cap) * 16, vk::MemoryCategory::kStaging);
  h.points_n = g.tensor("point count", 4, vk::MemoryCategory::kStaging);
  h.frame = g.tensor("evict frame", kVoxelEvictFrameBytes, vk::MemoryCategory::kStaging);
  std::vector<uint32_t> zeros(kWords, 0);
  h.counts = g.tensor("counts", kWords * 4, vk::MemoryCategory::kState, zeros.data());
  h.coords = g.tensor("coords", uint64_t(row_cap) * 16, vk::MemoryCategory::kState);
  h.feats = g.tensor("feats", uint64_t(row_cap) * 16, vk::MemoryCategory::kState);
  h.table.slots = voxel_table_slots(row_cap, point_cap);
  h.table.keys = g.tensor("keys", VoxelTable::key_bytes(h.table.slots), vk::MemoryCategory::kState);
  h.table.vals = g.tensor("vals", VoxelTable::word_bytes(h.table.slots), vk::MemoryCategory::kState);
  h.table.rows = g.tensor("rows", VoxelTable::word_bytes(h.table.slots), vk::MemoryCategory::kState);
  const uint32_t scratch_cap = std::max(point_cap, row_cap);
  VoxelScratch vs;
  vs.slots = g.tensor("slots", VoxelScratch::bytes_each(scratch_cap), vk::MemoryCategory::kActivations);
  vs.flags = g.tensor("flags", VoxelScratch::bytes_each(scratch_cap), vk::MemoryCategory::kActivations);
  vs.prefix = g.tensor("prefix", VoxelScratch::bytes_each(scratch_cap), vk::MemoryCategory::kActivations);
  vs.scan_blocks = g.tensor("blocks", prefix_scan_scratch_bytes(scratch_cap), vk::MemoryCategory::kActivations);
  VoxelEvictScratch es;
  es.keep = g.tensor("keep", uint64_t(row_cap) * 4, vk::MemoryCategory::kActivations);
  es.prefix = g.tensor("keep prefix", uint64_t(row_cap) * 4, vk::MemoryCategory::kActivations);
  es.scan_blocks = g.tensor("keep blocks", prefix_scan_scratch_bytes(row_cap), vk::MemoryCategory::kActivations);
  es.coords = g.tensor("scratch coords", uint64_t(row_cap) * 16, vk::MemoryCategory::kActivations);
  es.feats = g.tensor("scratch feats", uint64_t(row_cap) * 16, vk::MemoryCategory::kActivations);

  record_voxel_table_clear(g, h.table);
  h.seg_evict = g.begin_segment("evict");
  EXPECT_TRUE(record_voxel_evict(g, {row_cap, room}, h.frame, h.table, h.coords, h.feats, es, h.counts,
                                 {kRows, kEvicted, kEvictedTotal, kEvictOverflow, kScratch})
                  .is_ok());
  h.seg_insert = g.begin_segment("insert");
  vk::View points = g.tensor("points", uint64_t(point_cap) * 16, vk::MemoryCategory::kActivations);
  g.copy(h.points_in, 0, points.tensor, points.offset, uint64_t(point_cap) * 16);
  g.copy(h.points_n, 0, h.counts, kIn * 4, 4);
  h.cull_points = points;
  EXPECT_TRUE(record_voxel_cull_points(g, h.frame, points, point_cap, h.counts, kIn).is_ok());
  VoxelizeParams vp;
  vp.point_capacity = point_cap;
  vp.row_capacity = row_cap;
  EXPECT_TRUE(record_voxelize(g, vp, points, h.table, vs, h.coords, h.feats, h.counts, {kIn, kRows, kNew, kBase, kOverflow})
                  .is_ok());
  auto built = g.build();
  EXPECT_TRUE(built.has_value()) << built.status().message();
  if (!built) return h;
  h.graph = std::move(built).value();
  EXPECT_TRUE(h.graph->run(0).is_ok());
  return h;
}

Status insert(Harness& h, const std::vector<float>& pts, uint32_t n) {
  EP_RETURN_IF_ERROR(h.graph->write(h.points_in, pts.data(), uint64_t(n) * 16));
  EP_RETURN_IF_ERROR(h.graph->write(h.points_n, &n, 4));
  return h.graph->run(h.seg_insert);
}

Status evict(Harness& h, std::array<float, 3> camera, float radius) {
  const float block[4] = {camera[0], camera[1], camera[2], radius};
  EP_RETURN_IF_ERROR(h.graph->write(h.frame, block, sizeof(block)));
  return h.graph->run(h.seg_evict);
}

void expect_set(Harness& h, const VoxelSetReference& ref, const char* where) {
  std::vector<uint32_t> counts(kWords);
  ASSERT_TRUE(h.graph->download(h.counts, counts.data(), kWords * 4).is_ok());
  ASSERT_EQ(counts[kRows], ref.coords.size()) << where;
  std::vector<int32_t> coords(ref.coords.size() * 4);
  std::vector<float> feats(ref.coords.size() * 4);
  if (!ref.coords.empty()) {
    ASSERT_TRUE(h.graph->download(h.coords, coords.data(), coords.size() * 4).is_ok());
    ASSERT_TRUE(h.graph->download(h.feats, feats.data(), feats.size() * 4).is_ok());
  }
  for (size_t r = 0; r < ref.coords.size(); ++r) {
    for (int a = 0; a < 3; ++a) {
      ASSERT_EQ(coords[r * 4 + a], ref.coords[r][a]) << where << " row " << r;
      ASSERT_EQ(feats[r * 4 + a], ref.feats[r][a]) << where << " row " << r;
    }
  }
  // The table maps every row's coordinate to its row, and holds no other coordinate.
  std::vector<uint64_t> keys(h.table.slots);
  std::vector<uint32_t> rows(h.table.slots);
  ASSERT_TRUE(h.graph->download(h.table.keys.tensor, keys.data(), keys.size() * 8).is_ok());
  ASSERT_TRUE(h.graph->download(h.table.rows.tensor, rows.data(), rows.size() * 4).is_ok());
  std::map<std::array<int32_t, 3>, uint32_t> want;
  for (size_t r = 0; r < ref.coords.size(); ++r) want[ref.coords[r]] = uint32_t(r);
  size_t found = 0;
  for (uint32_t s = 0; s < h.table.slots; ++s) {
    if (keys[s] == ~0ull || rows[s] == 0xFFFFFFFFu) continue;
    const int32_t bias = 1 << 20, mask = (1 << 21) - 1;
    const std::array<int32_t, 3> c = {int32_t((keys[s] >> 42) & mask) - bias, int32_t((keys[s] >> 21) & mask) - bias,
                                      int32_t(keys[s] & mask) - bias};
    auto it = want.find(c);
    ASSERT_TRUE(it != want.end()) << where << ": the table holds a coordinate the set lacks";
    ASSERT_EQ(rows[s], it->second) << where;
    ++found;
  }
  EXPECT_EQ(found, ref.coords.size()) << where;
}

class VoxelEvictParity : public test::VkTest {};

TEST_F(VoxelEvictParity, RadiusAndRoomOverFramesWithReinsertion) {
  const uint32_t point_cap = 1500, row_cap = 4000, room = row_cap - point_cap;
  Harness h = build(point_cap, row_cap, room);
  ASSERT_TRUE(h.graph);
  VoxelSetReference ref;
  VoxelizeParams vp;
  vp.point_capacity = point_cap;
  vp.row_capacity = row_cap;
  uint64_t evicted_total = 0, room_evictions = 0, culled = 0;
  // The camera walks along x; the radius holds a part of the lattice. Frames alternate between
  // eviction by radius (some frames with no radius: room only) and insertion.
  for (uint32_t f = 0; f < 12; ++f) {
    const std::array<float, 3> camera = {-1.f + 0.2f * float(f), 0.1f, 0.f};
    const float radius = f % 4 == 3 ? 0.f : 1.1f;
    ASSERT_TRUE(evict(h, camera, radius).is_ok());
    const uint32_t e = voxel_evict_reference(camera, radius, room, &ref);
    evicted_total += e;
    if (radius == 0.f) room_evictions += e;
    expect_set(h, ref, "after eviction");
    std::vector<uint32_t> counts(kWords);
    ASSERT_TRUE(h.graph->download(h.counts, counts.data(), kWords * 4).is_ok());
    EXPECT_EQ(counts[kEvicted], e) << "frame " << f;
    EXPECT_EQ(counts[kEvictedTotal], evicted_total) << "frame " << f;
    EXPECT_EQ(counts[kEvictOverflow], 0u);
    const uint32_t n = f == 5 ? 0 : point_cap;
    auto pts = frame_points(std::max(n, 1u), 40 + f);
    ASSERT_TRUE(insert(h, pts, n).is_ok());  // the frame's points beyond the radius are not taken
    voxel_cull_points_reference(camera, radius, pts.data(), n);
    for (uint32_t i = 0; i < n; ++i) culled += pts[i * 4 + 3] != 0.f;
    voxelize_reference(vp, pts.data(), n, &ref);
    expect_set(h, ref, "after insertion");
    ASSERT_TRUE(h.graph->download(h.counts, counts.data(), kWords * 4).is_ok());
    EXPECT_EQ(counts[kOverflow], 0u) << "the room keeps a frame's new voxels from overflowing";
  }
  EXPECT_GT(evicted_total, room_evictions) << "some frames evicted by radius";
  EXPECT_GT(room_evictions, 0u) << "some frames evicted the oldest rows for room";
  EXPECT_GT(culled, 0u) << "some points lay beyond the radius";
}

TEST_F(VoxelEvictParity, NothingEvictedLeavesSetAndTableAsTheyWere) {
  const uint32_t point_cap = 1000, row_cap = 3000;
  Harness h = build(point_cap, row_cap, row_cap - point_cap);
  ASSERT_TRUE(h.graph);
  auto pts = frame_points(point_cap, 3);
  ASSERT_TRUE(insert(h, pts, point_cap).is_ok());
  auto snapshot = [&]() {
    std::vector<uint32_t> all;
    for (vk::TensorId t : {h.coords, h.feats, h.table.keys.tensor, h.table.vals.tensor, h.table.rows.tensor}) {
      std::vector<uint32_t> w(h.graph->tensor_bytes(t) / 4);
      EXPECT_TRUE(h.graph->download(t, w.data(), w.size() * 4).is_ok());
      all.insert(all.end(), w.begin(), w.end());
    }
    return all;
  };
  const auto before = snapshot();
  ASSERT_TRUE(evict(h, {0.f, 0.f, 0.f}, 100.f).is_ok());  // every point within 100 m
  EXPECT_EQ(snapshot(), before);
  ASSERT_TRUE(evict(h, {0.f, 0.f, 0.f}, 0.f).is_ok());  // no radius, room to spare
  EXPECT_EQ(snapshot(), before);
}

}  // namespace
}  // namespace ep::ops
