#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <string>
#include <random>
#include <vector>

#include "embodied/ops/voxel_hash.h"
#include "support/vk_fixture.h"

namespace ep::ops {
namespace {

constexpr uint32_t kIn = 0, kRows = 1, kNew = 2, kBase = 3, kOverflow = 4, kCoarseRows = 5, kCoarseNew = 6,
                   kCoarseOverflow = 7, kWords = 8;

// Points on a coarse lattice (so voxels repeat) plus exact multiples of the voxel size, which
// sit on voxel boundaries where an inexact division would pick the wrong voxel.
std::vector<float> frame_points(uint32_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> cell(-40, 40);
  std::uniform_real_distribution<float> jitter(0.f, 0.0099f);
  std::vector<float> pts(n * 4, 0.f);
  for (uint32_t i = 0; i < n; ++i) {
    for (int a = 0; a < 3; ++a) {
      const int k = cell(rng);
      // Three kinds: float products k * 0.01f, decimal literals parsed as floats (k / 100 in
      // decimal, e.g. -0.8f), and points inside a voxel.
      if (i % 3 == 0) pts[i * 4 + a] = float(k) * 0.01f;
      else if (i % 3 == 1) pts[i * 4 + a] = std::strtof((std::to_string(k / 100) + "." + (k < 0 && k / 100 == 0 ? "" : "") +
                                                         std::to_string(100 + std::abs(k % 100)).substr(1)).c_str(), nullptr) *
                                             (k < 0 && k / 100 == 0 ? -1.f : 1.f);
      else pts[i * 4 + a] = float(k) * 0.01f + jitter(rng);
    }
  }
  return pts;
}

struct Harness {
  uint32_t point_cap, row_cap, coarse_cap;
  vk::TensorId points_in, points, params, counts, coords, feats, coarse;
  VoxelTable table, coarse_table;
  std::unique_ptr<vk::Graph> graph;
};

Harness build(uint32_t point_cap, uint32_t row_cap, uint32_t coarse_step) {
  Harness h{point_cap, row_cap, row_cap, {}, {}, {}, {}, {}, {}, {}, {}, {}, {}};
  vk::GraphBuilder g(test::device(), test::kernels());
  h.points_in = g.tensor("points in", point_cap * 16, vk::MemoryCategory::kStaging);
  h.params = g.tensor("params", 4, vk::MemoryCategory::kStaging);
  h.points = g.tensor("points", point_cap * 16, vk::MemoryCategory::kActivations);
  std::vector<uint32_t> zeros(kWords, 0);
  h.counts = g.tensor("counts", kWords * 4, vk::MemoryCategory::kState, zeros.data());
  h.coords = g.tensor("coords", row_cap * 16, vk::MemoryCategory::kState);
  h.feats = g.tensor("feats", row_cap * 16, vk::MemoryCategory::kState);
  h.coarse = g.tensor("coarse", row_cap * 16, vk::MemoryCategory::kState);
  auto make_table = [&](uint32_t rows, uint32_t inserts) {
    VoxelTable t;
    t.slots = voxel_table_slots(rows, inserts);
    t.keys = g.tensor("keys", VoxelTable::key_bytes(t.slots), vk::MemoryCategory::kState);
    t.vals = g.tensor("vals", VoxelTable::word_bytes(t.slots), vk::MemoryCategory::kState);
    t.rows = g.tensor("rows", VoxelTable::word_bytes(t.slots), vk::MemoryCategory::kState);
    return t;
  };
  h.table = make_table(row_cap, point_cap);
  h.coarse_table = make_table(row_cap, row_cap);
  const uint32_t scratch_cap = std::max(point_cap, row_cap);
  VoxelScratch s;
  s.slots = g.tensor("slots", VoxelScratch::bytes_each(scratch_cap), vk::MemoryCategory::kActivations);
  s.flags = g.tensor("flags", VoxelScratch::bytes_each(scratch_cap), vk::MemoryCategory::kActivations);
  s.prefix = g.tensor("prefix", VoxelScratch::bytes_each(scratch_cap), vk::MemoryCategory::kActivations);
  s.scan_blocks = g.tensor("blocks", 4096, vk::MemoryCategory::kActivations);

  // Segment 0: start-up (clear the persistent table). Segment 1: one frame.
  record_voxel_table_clear(g, h.table);
  g.begin_segment("frame");
  g.copy(h.points_in, 0, h.points, 0, point_cap * 16);
  g.copy(h.params, 0, h.counts, kIn * 4, 4);
  VoxelizeParams vp;
  vp.point_capacity = point_cap;
  vp.row_capacity = row_cap;
  EXPECT_TRUE(record_voxelize(g, vp, h.points, h.table, s, h.coords, h.feats, h.counts,
                              {kIn, kRows, kNew, kBase, kOverflow}).is_ok());
  // The strided set of the voxels so far (input count = rows).
  StridedSetParams sp{coarse_step, row_cap, row_cap};
  EXPECT_TRUE(record_strided_set(g, sp, h.coords, h.coarse_table, s, h.coarse, h.counts,
                                 {kRows, kCoarseRows, kCoarseNew, 0xFFFFFFFFu, kCoarseOverflow}).is_ok());
  auto built = g.build();
  EXPECT_TRUE(built.has_value()) << built.status().message();
  h.graph = std::move(built).value();
  EXPECT_TRUE(h.graph->run(0).is_ok());
  return h;
}

class VoxelHashParity : public test::VkTest {};

TEST_F(VoxelHashParity, IncrementalFirstOccurrenceOverFramesAndStridedSets) {
  const uint32_t point_cap = 3000, row_cap = 20000;
  Harness h = build(point_cap, row_cap, 4);
  ASSERT_TRUE(h.graph);
  VoxelSetReference ref;
  VoxelizeParams vp;
  vp.point_capacity = point_cap;
  vp.row_capacity = row_cap;
  const uint32_t sizes[] = {3000, 17, 0, 2500, 1};
  uint32_t total_points = 0;
  for (uint32_t f = 0; f < 5; ++f) {
    const uint32_t n = sizes[f];
    auto pts = frame_points(std::max(n, 1u), 100 + f);
    ASSERT_TRUE(h.graph->write(h.points_in, pts.data(), uint64_t(n) * 16).is_ok());
    ASSERT_TRUE(h.graph->write(h.params, &n, 4).is_ok());
    ASSERT_TRUE(h.graph->run(1).is_ok());
    voxelize_reference(vp, pts.data(), n, &ref);
    total_points += n;

    std::vector<uint32_t> counts(kWords);
    ASSERT_TRUE(h.graph->download(h.counts, counts.data(), kWords * 4).is_ok());
    ASSERT_EQ(counts[kRows], ref.coords.size()) << "frame " << f;
    EXPECT_EQ(counts[kBase], total_points);
    EXPECT_EQ(counts[kOverflow], 0u);
    std::vector<int32_t> coords(ref.coords.size() * 4);
    std::vector<float> feats(ref.coords.size() * 4);
    ASSERT_TRUE(h.graph->download(h.coords, coords.data(), coords.size() * 4).is_ok());
    ASSERT_TRUE(h.graph->download(h.feats, feats.data(), feats.size() * 4).is_ok());
    for (size_t r = 0; r < ref.coords.size(); ++r) {
      for (int a = 0; a < 3; ++a) {
        ASSERT_EQ(coords[r * 4 + a], ref.coords[r][a]) << "row " << r << " frame " << f;
        ASSERT_EQ(feats[r * 4 + a], ref.feats[r][a]) << "row " << r << " frame " << f;
      }
    }
    std::vector<std::array<int32_t, 3>> coarse_ref;
    strided_set_reference(4, ref.coords, &coarse_ref);
    ASSERT_EQ(counts[kCoarseRows], coarse_ref.size());
    std::vector<int32_t> coarse(coarse_ref.size() * 4);
    ASSERT_TRUE(h.graph->download(h.coarse, coarse.data(), coarse.size() * 4).is_ok());
    for (size_t r = 0; r < coarse_ref.size(); ++r)
      for (int a = 0; a < 3; ++a) ASSERT_EQ(coarse[r * 4 + a], coarse_ref[r][a]) << "coarse row " << r;
  }
}

TEST_F(VoxelHashParity, FullRowsDropNewVoxelsAndCountThem) {
  const uint32_t point_cap = 2000, row_cap = 500;
  Harness h = build(point_cap, row_cap, 2);
  ASSERT_TRUE(h.graph);
  VoxelSetReference ref;
  VoxelizeParams vp;
  vp.point_capacity = point_cap;
  vp.row_capacity = row_cap;
  uint32_t dropped = 0;
  for (uint32_t f = 0; f < 2; ++f) {
    const uint32_t n = 2000;
    auto pts = frame_points(n, 7 + f);
    ASSERT_TRUE(h.graph->write(h.points_in, pts.data(), uint64_t(n) * 16).is_ok());
    ASSERT_TRUE(h.graph->write(h.params, &n, 4).is_ok());
    ASSERT_TRUE(h.graph->run(1).is_ok());
    dropped += voxelize_reference(vp, pts.data(), n, &ref);
  }
  std::vector<uint32_t> counts(kWords);
  ASSERT_TRUE(h.graph->download(h.counts, counts.data(), kWords * 4).is_ok());
  EXPECT_EQ(counts[kRows], row_cap);
  EXPECT_EQ(ref.coords.size(), row_cap);
  EXPECT_GT(counts[kOverflow], 0u);
  // The kept rows are the first row_cap voxels in arrival order, exactly.
  std::vector<int32_t> coords(row_cap * 4);
  ASSERT_TRUE(h.graph->download(h.coords, coords.data(), coords.size() * 4).is_ok());
  for (uint32_t r = 0; r < row_cap; ++r)
    for (int a = 0; a < 3; ++a) ASSERT_EQ(coords[r * 4 + a], ref.coords[r][a]);
}

}  // namespace
}  // namespace ep::ops

#include <map>

#include "embodied/ops/kernel_map.h"

namespace ep::ops {
namespace {

// A long, flat set (a corridor floor 20 m along x at a 16 cm stride, as a pruned head level
// holds): every row gets its table slot (no probe runs out) and every neighbour is found by the
// kernel map, in a table of the size the networks give such a set.
TEST_F(VoxelHashParity, LongStructuredSetsHashWithoutRunningOutOfProbes) {
  constexpr uint32_t kCount = 0, kOver = 1;
  std::vector<Coord> coords;
  for (int x = -400; x < 1600 && coords.size() < 2000; x += 16)
    for (int y = -48; y <= 48 && coords.size() < 2000; y += 16) coords.push_back({x, y, 0});
  const uint32_t n = uint32_t(coords.size()), cap = n;
  vk::GraphBuilder g(test::device(), test::kernels());
  std::vector<int32_t> c4(size_t(cap) * 4, 0);
  for (uint32_t r = 0; r < n; ++r)
    for (int a = 0; a < 3; ++a) c4[r * 4 + a] = coords[r][a];
  auto tc = g.tensor("coords", c4.size() * 4, vk::MemoryCategory::kWeights, c4.data());
  const uint32_t init[2] = {n, 0};
  auto counts = g.tensor("counts", 8, vk::MemoryCategory::kState, init);
  VoxelTable t;
  t.slots = voxel_table_slots(cap, cap);
  t.keys = g.tensor("keys", VoxelTable::key_bytes(t.slots), vk::MemoryCategory::kState);
  t.vals = g.tensor("vals", VoxelTable::word_bytes(t.slots), vk::MemoryCategory::kState);
  t.rows = g.tensor("rows", VoxelTable::word_bytes(t.slots), vk::MemoryCategory::kState);
  const KernelMapParams kp{3, 16, cap, kCount};
  auto nbr = g.tensor("nbr", uint64_t(cap) * 27 * 4, vk::MemoryCategory::kState);
  ASSERT_TRUE(record_index_rows(g, tc, cap, t, counts, kCount, kOver).is_ok());
  ASSERT_TRUE(record_kernel_map(g, kp, tc, t, nbr, counts).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());
  uint32_t got_counts[2];
  ASSERT_TRUE((*graph)->download(counts, got_counts, 8).is_ok());
  EXPECT_EQ(got_counts[kOver], 0u) << "rows lost to a table that ran out of probes";
  std::map<Coord, uint32_t> in_map;
  for (uint32_t r = 0; r < n; ++r) in_map[coords[r]] = r;
  std::vector<uint32_t> want, got(size_t(n) * 27);
  kernel_map_reference(kp, coords, in_map, &want);
  ASSERT_TRUE((*graph)->download(nbr, got.data(), got.size() * 4).is_ok());
  EXPECT_EQ(got, want);
}

}  // namespace
}  // namespace ep::ops
