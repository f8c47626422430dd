// Densify (sparse rows at stride `cell` -> the planes of a dense C4 volume) and the per-cell
// channel argmax, against their references.
#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <vector>

#include "embodied/ops/conv3d.h"
#include "embodied/ops/dense_grid.h"
#include "support/parity.h"
#include "support/vk_fixture.h"

namespace ep::ops {
namespace {

using test::GuardedBuffer;

class DenseGrid : public test::VkTest {};

TEST_F(DenseGrid, DensifyWritesRowsToTheirCellsAndZeroesTheRest) {
  DensifyParams p;
  p.channels = 8;
  p.capacity = 64;
  p.rows_count = 1;
  p.cell = 64;
  p.x = 5, p.y = 4, p.z = 3;
  p.channel_offset = 4;  // after one plane of other channels
  const uint32_t total_channels = 16, rows = 37;
  std::mt19937 rng(5);
  std::vector<std::array<int32_t, 3>> coords;
  std::vector<int32_t> c4(p.capacity * 4, 0);
  for (uint32_t r = 0; r < rows; ++r) {
    // distinct cells, some outside the grid (skipped)
    const int32_t x = int32_t(r % 6), y = int32_t((r / 6) % 4), z = int32_t(r / 24);
    coords.push_back({x * 64, y * 64, z * 64});
    for (int a = 0; a < 3; ++a) c4[r * 4 + a] = coords.back()[a];
  }
  auto feats = test::random_floats(size_t(p.capacity) * p.channels, 9);
  const uint64_t cells = p.cells();
  // The volume starts with garbage: densify zeroes its planes; the other planes stay.
  auto init = test::random_floats(size_t(total_channels) * cells, 10);
  std::vector<float> init4(conv3d_volume_bytes(total_channels, p.x, p.y, p.z) / 4);
  cxyz_to_c4(total_channels, cells, init.data(), init4.data());
  std::vector<uint32_t> counts = {0, rows};
  vk::GraphBuilder g(test::device(), test::kernels());
  auto tc = g.tensor("counts", 8, vk::MemoryCategory::kState, counts.data());
  auto tco = g.tensor("coords", c4.size() * 4, vk::MemoryCategory::kState, c4.data());
  auto tf = g.tensor("feats", feats.size() * 4, vk::MemoryCategory::kState, feats.data());
  GuardedBuffer vol(g, "volume", init4.size(), init4.data());
  ASSERT_TRUE(record_densify(g, p, tco, tf, vol.view(), tc).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());
  std::vector<float> want = init;
  densify_reference(p, coords, feats.data(), want.data());
  std::vector<float> got4 = vol.read(**graph), got(want.size());
  c4_to_cxyz(total_channels, cells, got4.data(), got.data());
  EXPECT_EQ(got, want);
  EXPECT_TRUE(vol.guards_intact(**graph));
}

TEST_F(DenseGrid, ArgmaxTakesTheFirstLargestChannel) {
  const uint32_t C = 81;
  const uint64_t cells = 7 * 5 * 3;
  auto v = test::random_floats(size_t(C) * cells, 3);
  for (uint64_t i = 0; i < cells; i += 4) v[(i % C) * cells + i] = v[((i + 7) % C) * cells + i] = 5.f;  // ties
  std::vector<float> v4(conv3d_volume_bytes(C, 7, 5, 3) / 4);
  cxyz_to_c4(C, cells, v.data(), v4.data());
  vk::GraphBuilder g(test::device(), test::kernels());
  auto tv = g.tensor("volume", v4.size() * 4, vk::MemoryCategory::kState, v4.data());
  GuardedBuffer labels(g, "labels", cells);
  ASSERT_TRUE(record_channel_argmax(g, C, cells, tv, labels.view()).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());
  std::vector<uint32_t> want(cells);
  channel_argmax_reference(C, cells, v.data(), want.data());
  std::vector<float> got = labels.read(**graph);
  for (uint64_t i = 0; i < cells; ++i) {
    uint32_t u;
    std::memcpy(&u, &got[i], 4);
    EXPECT_EQ(u, want[i]) << i;
  }
  EXPECT_EQ(want[0], 0u);
  EXPECT_EQ(want[4], 4u);  // tie between channels 4 and 11: the first
  EXPECT_TRUE(labels.guards_intact(**graph));
}

}  // namespace
}  // namespace ep::ops
