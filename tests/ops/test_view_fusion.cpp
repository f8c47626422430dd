// View fusion at given points (the occupancy grid's cell centres): a window of views updated
// incrementally on the device (a new view added; when one leaves, the sums cleared and rebuilt
// from the window) equals the batch reference over the views in the window after every frame, through
// several wrap-arounds, written to the image channels of a dense volume (MODE 3). The window's
// maps are one tensor: a frame's dispatches do not depend on the window length.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <cstring>
#include <vector>

#include "embodied/ops/conv2d.h"
#include "embodied/ops/row_carry.h"
#include "embodied/ops/voxel_hash.h"
#include "embodied/ops/view_fusion.h"
#include "support/parity.h"
#include "support/vk_fixture.h"

namespace ep::ops {
namespace {

using test::GuardedBuffer;

// A camera at `eye` looking along +y (OpenCV axes: x right, y down = -z world, z forward = +y).
ViewSlotParams camera(float ex, float ey, float ez, float f, float yaw) {
  const float c = std::cos(yaw), s = std::sin(yaw);
  // world -> camera rotation rows: x_cam = (c, s, 0), y_cam = (0, 0, -1), z_cam = (-s, c, 0)
  const float r[3][3] = {{c, s, 0}, {0, 0, -1}, {-s, c, 0}};
  float e[3][4];
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) e[i][j] = r[i][j];
    e[i][3] = -(r[i][0] * ex + r[i][1] * ey + r[i][2] * ez);
  }
  const float k[3][3] = {{f, 0, 320}, {0, f, 240}, {0, 0, 1}};
  ViewSlotParams v;
  v.active = true;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j) {
      float acc = 0;
      for (int m = 0; m < 3; ++m) acc += k[i][m] * e[m][j];
      v.projection[i * 4 + j] = acc;
    }
  v.projection[15] = 1.f;
  v.scale_x = 480.f / 640.f;
  v.scale_y = 1.f;
  return v;
}

class GridFusion : public test::VkTest {};

TEST_F(GridFusion, WindowedIncrementalVolumeEqualsBatch) {
  constexpr uint32_t X = 7, Y = 6, Z = 5, cells = X * Y * Z, C = 12, H = 15, W = 17, slots = 3, frames = 8;
  std::vector<std::array<float, 3>> pts(cells);
  std::vector<float> pts4(cells * 4, 0.f);
  for (uint32_t i = 0; i < X; ++i)
    for (uint32_t j = 0; j < Y; ++j)
      for (uint32_t k = 0; k < Z; ++k) {
        const uint32_t r = (i * Y + j) * Z + k;
        pts[r] = {-1.2f + 0.4f * (i + 0.5f), 0.5f + 0.4f * (j + 0.5f), -0.3f + 0.4f * (k + 0.5f)};
        for (int a = 0; a < 3; ++a) pts4[r * 4 + a] = pts[r][a];
      }
  std::vector<ViewSlotParams> cams;
  std::vector<std::vector<float>> maps;
  for (uint32_t f = 0; f < frames; ++f) {
    // Some cells behind the camera or outside the image, some in the border band (the quirk).
    cams.push_back(camera(-0.3f + 0.1f * f, -0.2f * float(f % 3), 0.2f, 300.f + 40.f * float(f % 2), 0.25f * float(f) - 0.9f));
    auto m = test::random_floats(size_t(C) * H * W, 100 + f);
    std::vector<float> m4(size_t(c4(C)) * H * W * 4);
    nchw_to_c4(1, C, H, W, m.data(), m4.data());
    maps.push_back(std::move(m4));
  }
  ViewFusionLevel l;
  l.channels = C;
  l.map_h = H;
  l.map_w = W;
  l.capacity = cells;
  l.rows_count = 0;
  l.old_rows_count = 0;  // every row exists before a frame: both slots of counts hold `cells`
  l.centres = true;
  const uint32_t extra_channels = 8;  // the volume has more planes after the image ones
  vk::GraphBuilder g(test::device(), test::kernels());
  std::vector<uint32_t> counts = {cells, 0};
  auto tc = g.tensor("counts", 8, vk::MemoryCategory::kState, counts.data());
  auto tpts = g.tensor("centres", pts4.size() * 4, vk::MemoryCategory::kWeights, pts4.data());
  auto latest = g.tensor("latest map", l.map_bytes(), vk::MemoryCategory::kStaging);
  auto params = g.tensor("params", view_params_bytes(slots), vk::MemoryCategory::kStaging);
  auto sums = g.tensor("sums", uint64_t(cells) * c4(C) * 16, vk::MemoryCategory::kState);
  auto views = g.tensor("views", uint64_t(cells) * 4, vk::MemoryCategory::kState);
  auto window = g.tensor("window", view_window_bytes(l, slots), vk::MemoryCategory::kState);
  GuardedBuffer volume(g, "volume", size_t(c4(C) + extra_channels / 4) * cells * 4);
  ASSERT_TRUE(record_window_store(g, l, slots, latest, window, params).is_ok());
  ASSERT_TRUE(record_view_fusion(g, l, slots, tpts, window, sums, views, params, tc).is_ok());
  ASSERT_TRUE(record_view_fusion_volume(g, l, sums, views, volume.view(), tc).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();

  std::vector<ViewSlotParams> entries(slots + 1);
  std::vector<uint32_t> words(view_params_bytes(slots) / 4);
  for (uint32_t f = 0; f < frames; ++f) {
    const uint32_t slot = f % slots;
    const uint32_t evict = f >= slots ? slot : kNoSlot;
    if (evict != kNoSlot) entries[slots] = entries[evict];
    entries[slot] = cams[f];
    write_view_params_header(words, slot, evict, evict != kNoSlot ? slots : kNoSlot);
    for (uint32_t s = 0; s <= slots; ++s) write_view_params_slot(words, s, entries[s]);
    ASSERT_TRUE((*graph)->write(params, words.data(), words.size() * 4).is_ok());
    ASSERT_TRUE((*graph)->write(latest, maps[f].data(), l.map_bytes()).is_ok());
    ASSERT_TRUE((*graph)->run(0).is_ok());

    std::vector<ViewReference> window;
    for (uint32_t v = f + 1 >= slots ? f + 1 - slots : 0; v <= f; ++v) window.push_back({maps[v].data(), cams[v]});
    std::vector<float> want;
    std::vector<uint32_t> want_counts;
    view_fusion_reference_points(l, pts, window, &want, &want_counts);
    std::vector<float> vol = volume.read(**graph), got(size_t(cells) * C);
    for (uint32_t r = 0; r < cells; ++r)
      for (uint32_t ch = 0; ch < C; ++ch) got[size_t(r) * C + ch] = vol[((ch / 4) * cells + r) * 4 + ch % 4];
    std::vector<uint32_t> got_counts(cells);
    ASSERT_TRUE((*graph)->download(views, got_counts.data(), cells * 4).is_ok());
    EXPECT_EQ(got_counts, want_counts) << "frame " << f;
    // Sums of up to 3 samples: float rounding only.
    EXPECT_PARITY(got, want, 1e-12, 2e-6) << "frame " << f;
    EXPECT_TRUE(volume.guards_intact(**graph));
    uint32_t seen = 0;
    for (uint32_t r = 0; r < cells; ++r) seen += want_counts[r] > 0;
    EXPECT_GT(seen, cells / 8) << "frame " << f << ": the views should see part of the grid";
  }
  // The planes after the image channels are untouched (they still hold the buffer's sentinel).
  std::vector<float> vol = volume.read(**graph);
  for (size_t i = size_t(c4(C)) * cells * 4; i < vol.size(); ++i) {
    uint32_t bits;
    std::memcpy(&bits, &vol[i], 4);
    ASSERT_EQ(bits, GuardedBuffer::kSentinel) << i;
  }
}

// A view whose projection lands in the border band (481 > 480: invalid) still adds its nearest
// sample (column round(481 / 480 * 16) = 16 is inside a 17-wide map) but is not counted.
TEST_F(GridFusion, BorderBandViewIsSummedButNotCounted) {
  constexpr uint32_t C = 4, H = 9, W = 17;
  ViewFusionLevel l;
  l.channels = C, l.map_h = H, l.map_w = W, l.capacity = 1, l.rows_count = 0, l.old_rows_count = 1, l.centres = true;
  std::vector<ViewSlotParams> cams(2);
  for (int v = 0; v < 2; ++v) {
    cams[v].active = true;
    cams[v].projection = {100.f, 0, v == 0 ? 240.f : 481.f, 0, 0, 100.f, 240.f, 0, 0, 0, 1.f, 0, 0, 0, 0, 1.f};
  }
  std::vector<std::vector<float>> maps;
  for (int v = 0; v < 2; ++v) {
    std::vector<float> m(size_t(H) * W * 4);
    for (size_t i = 0; i < m.size(); ++i) m[i] = float(i % 97) + 1000.f * float(v);
    maps.push_back(m);
  }
  const float pt[4] = {0.f, 0.f, 1.f, 0.f};
  std::vector<uint32_t> counts = {1, 0};
  std::vector<uint32_t> words(view_params_bytes(2) / 4);
  write_view_params_header(words, kNoSlot, kNoSlot);
  for (uint32_t s = 0; s < 2; ++s) write_view_params_slot(words, s, cams[s]);
  vk::GraphBuilder g(test::device(), test::kernels());
  auto tc = g.tensor("counts", 8, vk::MemoryCategory::kState, counts.data());
  auto tp = g.tensor("point", 16, vk::MemoryCategory::kState, pt);
  auto params = g.tensor("params", words.size() * 4, vk::MemoryCategory::kState, words.data());
  auto sums = g.tensor("sums", 16, vk::MemoryCategory::kState);
  auto views = g.tensor("views", 4, vk::MemoryCategory::kState);
  auto vol = g.tensor("volume", 16, vk::MemoryCategory::kState);
  std::vector<float> both(maps[0]);
  both.insert(both.end(), maps[1].begin(), maps[1].end());
  auto window = g.tensor("window", view_window_bytes(l, 2), vk::MemoryCategory::kState, both.data());
  ASSERT_TRUE(record_view_fusion(g, l, 2, tp, window, sums, views, params, tc).is_ok());
  ASSERT_TRUE(record_view_fusion_volume(g, l, sums, views, vol, tc).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());
  uint32_t n = 0;
  float got[4];
  ASSERT_TRUE((*graph)->download(views, &n, 4).is_ok());
  ASSERT_TRUE((*graph)->download(vol, got, 16).is_ok());
  EXPECT_EQ(n, 1u);
  const uint32_t pix0 = 4 * W + 8, pix1 = 4 * W + 16;  // centre; last column
  for (int c = 0; c < 4; ++c) EXPECT_EQ(got[c], maps[0][pix0 * 4 + c] + maps[1][pix1 * 4 + c]) << c;
  std::vector<ViewReference> refs = {{maps[0].data(), cams[0]}, {maps[1].data(), cams[1]}};
  std::vector<float> want;
  std::vector<uint32_t> want_n;
  view_fusion_reference_points(l, {{0.f, 0.f, 1.f}}, refs, &want, &want_n);
  EXPECT_EQ(want_n[0], 1u);
  EXPECT_EQ(want[0], got[0]);
}

}  // namespace
}  // namespace ep::ops

namespace ep::ops {
namespace {

// Sparse rows whose set changes every frame (rows dropped, reordered, added) with the window's
// state carried over by coordinate (ops/row_carry.h) and the fresh rows flagged: after every
// frame each row's fused image features equal the batch reference over the window's views.
class SparseFusion : public test::VkTest {};

TEST_F(SparseFusion, CarriedRowsWithFreshFlagsEqualBatchOverTheWindow) {
  constexpr uint32_t C = 8, H = 13, W = 11, slots = 3, frames = 9, capacity = 600, sparse_c = 4;
  constexpr uint32_t kRows = 0, kPrev = 1, kOverflow = 2;
  ViewFusionLevel l;
  l.channels = C;
  l.map_h = H;
  l.map_w = W;
  l.capacity = capacity;
  l.rows_count = kRows;
  l.old_rows_count = kPrev;  // unused with fresh flags
  l.voxel_size = 0.1f;
  vk::GraphBuilder g(test::device(), test::kernels());
  std::vector<uint32_t> zeros = {0, 0, 0};
  auto tc = g.tensor("counts", 12, vk::MemoryCategory::kState, zeros.data());
  auto coords_in = g.tensor("coords in", uint64_t(capacity) * 16, vk::MemoryCategory::kStaging);
  auto count_in = g.tensor("count in", 4, vk::MemoryCategory::kStaging);
  auto coords = g.tensor("coords", uint64_t(capacity) * 16, vk::MemoryCategory::kState);
  std::vector<float> zero_sparse(size_t(capacity) * sparse_c, 0.f);
  auto sparse = g.tensor("sparse", zero_sparse.size() * 4, vk::MemoryCategory::kWeights, zero_sparse.data());
  auto latest = g.tensor("latest map", l.map_bytes(), vk::MemoryCategory::kStaging);
  auto params = g.tensor("params", view_params_bytes(slots), vk::MemoryCategory::kStaging);
  std::vector<float> zero_sums(size_t(capacity) * c4(C) * 4, 0.f);
  auto sums = g.tensor("sums", zero_sums.size() * 4, vk::MemoryCategory::kState, zero_sums.data());
  std::vector<uint32_t> zero_views(capacity, 0);
  auto views = g.tensor("views", uint64_t(capacity) * 4, vk::MemoryCategory::kState, zero_views.data());
  auto window = g.tensor("window", view_window_bytes(l, slots), vk::MemoryCategory::kState);
  VoxelTable t;
  t.slots = voxel_table_slots(capacity, capacity);
  t.keys = g.tensor("keys", VoxelTable::key_bytes(t.slots), vk::MemoryCategory::kActivations);
  t.vals = g.tensor("vals", VoxelTable::word_bytes(t.slots), vk::MemoryCategory::kActivations);
  t.rows = g.tensor("rows", VoxelTable::word_bytes(t.slots), vk::MemoryCategory::kActivations);
  RowCarryBuffers b;
  b.prev_coords = g.tensor("previous coords", uint64_t(capacity) * 16, vk::MemoryCategory::kState);
  b.scratch_state = g.tensor("scratch sums", zero_sums.size() * 4, vk::MemoryCategory::kActivations);
  b.scratch_words = g.tensor("scratch views", uint64_t(capacity) * 4, vk::MemoryCategory::kActivations);
  b.fresh = g.tensor("fresh", uint64_t(capacity) * 4, vk::MemoryCategory::kActivations);
  GuardedBuffer fused(g, "fused", size_t(capacity) * (sparse_c + C));
  g.copy(coords_in, 0, coords, 0, uint64_t(capacity) * 16);
  g.copy(count_in, 0, tc, kRows * 4, 4);
  ASSERT_TRUE(record_index_rows(g, coords, capacity, t, tc, kRows, kOverflow).is_ok());
  ASSERT_TRUE(record_row_carry(g, {C, capacity, kRows, kPrev}, coords, t, sums, views, b, tc).is_ok());
  ASSERT_TRUE(record_window_store(g, l, slots, latest, window, params).is_ok());
  ASSERT_TRUE(record_view_fusion(g, l, slots, coords, window, sums, views, params, tc, b.fresh).is_ok());
  ASSERT_TRUE(record_view_fusion_concat(g, l, sparse_c, sparse, sums, views, fused.view(), tc).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();

  std::mt19937 rng(11);
  std::vector<ViewSlotParams> cams, entries(slots + 1);
  std::vector<std::vector<float>> maps;
  std::vector<uint32_t> words(view_params_bytes(slots) / 4);
  std::vector<Coord> rows;
  int next = 0;
  for (uint32_t f = 0; f < frames; ++f) {
    cams.push_back(camera(-0.3f + 0.1f * f, -0.2f * float(f % 3), 0.2f, 300.f + 40.f * float(f % 2), 0.25f * float(f) - 0.9f));
    auto m = test::random_floats(size_t(C) * H * W, 200 + f);
    std::vector<float> m4(size_t(c4(C)) * H * W * 4);
    nchw_to_c4(1, C, H, W, m.data(), m4.data());
    maps.push_back(std::move(m4));
    // Rows: drop some, shuffle on odd frames, append new ones (a lattice in front of the cameras).
    std::vector<Coord> kept;
    for (const Coord& c : rows)
      if (f % 2 == 0 || rng() % 4 != 0) kept.push_back(c);
    if (f % 2 == 1) std::shuffle(kept.begin(), kept.end(), rng);
    for (uint32_t i = 0; i < 60 && kept.size() < capacity; ++i, ++next) {
      kept.push_back({next % 17 - 8, 5 + next / 17 % 12, next / 204 - 3});
    }
    rows = kept;
    const uint32_t n = uint32_t(rows.size());
    std::vector<int32_t> c4rows(size_t(n) * 4, 0);
    for (uint32_t r = 0; r < n; ++r)
      for (int a = 0; a < 3; ++a) c4rows[r * 4 + a] = rows[r][a];
    ASSERT_TRUE((*graph)->write(coords_in, c4rows.data(), c4rows.size() * 4).is_ok());
    ASSERT_TRUE((*graph)->write(count_in, &n, 4).is_ok());
    const uint32_t slot = f % slots;
    const uint32_t evict = f >= slots ? slot : kNoSlot;
    if (evict != kNoSlot) entries[slots] = entries[evict];
    entries[slot] = cams[f];
    write_view_params_header(words, slot, evict, evict != kNoSlot ? slots : kNoSlot);
    for (uint32_t s = 0; s <= slots; ++s) write_view_params_slot(words, s, entries[s]);
    ASSERT_TRUE((*graph)->write(params, words.data(), words.size() * 4).is_ok());
    ASSERT_TRUE((*graph)->write(latest, maps[f].data(), l.map_bytes()).is_ok());
    ASSERT_TRUE((*graph)->run(0).is_ok());

    std::vector<ViewReference> window;
    for (uint32_t v = f + 1 >= slots ? f + 1 - slots : 0; v <= f; ++v) window.push_back({maps[v].data(), cams[v]});
    std::vector<float> want;
    std::vector<uint32_t> want_counts;
    view_fusion_reference(l, rows, window, &want, &want_counts);
    std::vector<float> out = fused.read(**graph), got(size_t(n) * C);
    for (uint32_t r = 0; r < n; ++r)
      for (uint32_t ch = 0; ch < C; ++ch) got[size_t(r) * C + ch] = out[size_t(r) * (sparse_c + C) + sparse_c + ch];
    std::vector<uint32_t> got_counts(n);
    ASSERT_TRUE((*graph)->download(views, got_counts.data(), uint64_t(n) * 4).is_ok());
    EXPECT_EQ(got_counts, want_counts) << "frame " << f;
    EXPECT_PARITY(got, want, 1e-12, 2e-6) << "frame " << f;
    EXPECT_TRUE(fused.guards_intact(**graph));
    uint32_t seen = 0;
    for (uint32_t r = 0; r < n; ++r) seen += want_counts[r] > 0;
    EXPECT_GT(seen, n / 8) << "frame " << f << ": the views should see part of the rows";
  }
}

// One frame's fusion of a level (store, update, concat) records the same dispatches for a
// window of 4 views and of 16: the window is one tensor and the update loops over its slots.
uint32_t fusion_dispatches(uint32_t slots) {
  ViewFusionLevel l;
  l.channels = 8, l.map_h = 9, l.map_w = 7, l.capacity = 100, l.rows_count = 0, l.old_rows_count = 1;
  vk::GraphBuilder g(test::device(), test::kernels());
  auto tc = g.tensor("counts", 8, vk::MemoryCategory::kState);
  auto coords = g.tensor("coords", uint64_t(l.capacity) * 16, vk::MemoryCategory::kState);
  auto latest = g.tensor("latest", l.map_bytes(), vk::MemoryCategory::kState);
  auto window = g.tensor("window", view_window_bytes(l, slots), vk::MemoryCategory::kState);
  auto params = g.tensor("params", view_params_bytes(slots), vk::MemoryCategory::kStaging);
  auto sums = g.tensor("sums", uint64_t(l.capacity) * c4(l.channels) * 16, vk::MemoryCategory::kState);
  auto views = g.tensor("views", uint64_t(l.capacity) * 4, vk::MemoryCategory::kState);
  auto sparse = g.tensor("sparse", uint64_t(l.capacity) * 16, vk::MemoryCategory::kState);
  auto fused = g.tensor("fused", uint64_t(l.capacity) * (4 + l.channels) * 4, vk::MemoryCategory::kState);
  auto fresh = g.tensor("fresh", uint64_t(l.capacity) * 4, vk::MemoryCategory::kState);
  EXPECT_TRUE(record_window_store(g, l, slots, latest, window, params).is_ok());
  EXPECT_TRUE(record_view_fusion(g, l, slots, coords, window, sums, views, params, tc, fresh).is_ok());
  EXPECT_TRUE(record_view_fusion_concat(g, l, 4, sparse, sums, views, fused, tc).is_ok());
  auto plan = g.plan();
  EXPECT_TRUE(plan.has_value()) << plan.status().message();
  return plan ? plan->footprint.dispatches : 0;
}

TEST_F(SparseFusion, DispatchesPerFrameDoNotDependOnTheWindowLength) {
  const uint32_t four = fusion_dispatches(4), sixteen = fusion_dispatches(16);
  EXPECT_GT(four, 0u);
  EXPECT_EQ(four, sixteen);
  EXPECT_LE(four, 5u);  // store; indirect arguments and update; indirect arguments and concat
}

}  // namespace
}  // namespace ep::ops
