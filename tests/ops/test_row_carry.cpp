// ops/row_carry against its reference over frames of a rebuilt set: rows reordered, dropped and
// added; the same rows with new ones appended (the state untouched, only the new rows fresh).
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <vector>

#include "embodied/ops/row_carry.h"
#include "embodied/ops/voxel_hash.h"
#include "support/vk_fixture.h"

namespace ep::ops {
namespace {

constexpr uint32_t kRows = 0, kPrev = 1, kOverflow = 2, kWords = 3;

struct Harness {
  uint32_t capacity = 0, channels = 0;
  vk::TensorId coords_in, count_in, counts, coords, prev_coords, state, words, fresh;
  std::unique_ptr<vk::Graph> graph;
};

Harness build(uint32_t capacity, uint32_t channels) {
  Harness h;
  h.capacity = capacity;
  h.channels = channels;
  const uint32_t c4 = (channels + 3) / 4;
  vk::GraphBuilder g(test::device(), test::kernels());
  h.coords_in = g.tensor("coords in", uint64_t(capacity) * 16, vk::MemoryCategory::kStaging);
  h.count_in = g.tensor("count in", 4, vk::MemoryCategory::kStaging);
  std::vector<uint32_t> zeros(kWords, 0);
  h.counts = g.tensor("counts", kWords * 4, vk::MemoryCategory::kState, zeros.data());
  h.coords = g.tensor("coords", uint64_t(capacity) * 16, vk::MemoryCategory::kState);
  h.prev_coords = g.tensor("previous coords", uint64_t(capacity) * 16, vk::MemoryCategory::kState);
  std::vector<float> zero_state(size_t(capacity) * c4 * 4, 0.f);
  h.state = g.tensor("state", uint64_t(capacity) * c4 * 16, vk::MemoryCategory::kState, zero_state.data());
  std::vector<uint32_t> zero_words(capacity, 0);
  h.words = g.tensor("words", uint64_t(capacity) * 4, vk::MemoryCategory::kState, zero_words.data());
  h.fresh = g.tensor("fresh", uint64_t(capacity) * 4, vk::MemoryCategory::kState);
  VoxelTable t;
  t.slots = voxel_table_slots(capacity, capacity);
  t.keys = g.tensor("keys", VoxelTable::key_bytes(t.slots), vk::MemoryCategory::kActivations);
  t.vals = g.tensor("vals", VoxelTable::word_bytes(t.slots), vk::MemoryCategory::kActivations);
  t.rows = g.tensor("rows", VoxelTable::word_bytes(t.slots), vk::MemoryCategory::kActivations);
  RowCarryBuffers b;
  b.prev_coords = h.prev_coords;
  b.scratch_state = g.tensor("scratch state", uint64_t(capacity) * c4 * 16, vk::MemoryCategory::kActivations);
  b.scratch_words = g.tensor("scratch words", uint64_t(capacity) * 4, vk::MemoryCategory::kActivations);
  b.fresh = h.fresh;
  g.begin_segment("frame");
  g.copy(h.coords_in, 0, h.coords, 0, uint64_t(capacity) * 16);
  g.copy(h.count_in, 0, h.counts, kRows * 4, 4);
  EXPECT_TRUE(record_index_rows(g, h.coords, capacity, t, h.counts, kRows, kOverflow).is_ok());
  EXPECT_TRUE(record_row_carry(g, {channels, capacity, kRows, kPrev}, h.coords, t, h.state, h.words, b, h.counts).is_ok());
  auto built = g.build();
  EXPECT_TRUE(built.has_value()) << built.status().message();
  if (built) h.graph = std::move(built).value();
  return h;
}

class RowCarryParity : public test::VkTest {};

TEST_F(RowCarryParity, StateFollowsCoordinatesOverReorderedDroppedAndNewRows) {
  const uint32_t capacity = 3000, channels = 10, c4 = 3;
  Harness h = build(capacity, channels);
  ASSERT_TRUE(h.graph);
  std::mt19937 rng(5);
  std::vector<Coord> prev;
  std::vector<float> prev_state;
  std::vector<uint32_t> prev_words;
  int next_coord = 0;
  for (uint32_t f = 0; f < 6; ++f) {
    // This frame's rows: the previous ones (shuffled and thinned on odd frames, kept in order
    // on even ones), then new coordinates.
    std::vector<Coord> rows;
    for (const Coord& c : prev) {
      if (f % 2 == 1 && rng() % 3 == 0) continue;
      rows.push_back(c);
    }
    if (f % 2 == 1) std::shuffle(rows.begin(), rows.end(), rng);
    const uint32_t add = std::min<uint32_t>(capacity - uint32_t(rows.size()), 300 + 100 * f);
    for (uint32_t i = 0; i < add; ++i, ++next_coord) rows.push_back({next_coord % 37 * 8, next_coord / 37 % 37 * 8, next_coord / 1369 * 8 - 64});
    const uint32_t n = uint32_t(rows.size());
    std::vector<int32_t> c4rows(size_t(n) * 4, 0);
    for (uint32_t r = 0; r < n; ++r)
      for (int a = 0; a < 3; ++a) c4rows[r * 4 + a] = rows[r][a];
    ASSERT_TRUE(h.graph->write(h.coords_in, c4rows.data(), c4rows.size() * 4).is_ok());
    ASSERT_TRUE(h.graph->write(h.count_in, &n, 4).is_ok());
    ASSERT_TRUE(h.graph->run(1).is_ok());

    std::vector<float> want_state;
    std::vector<uint32_t> want_words, want_fresh;
    row_carry_reference(channels, prev, prev_state, prev_words, rows, &want_state, &want_words, &want_fresh);
    std::vector<float> state(size_t(n) * c4 * 4);
    std::vector<uint32_t> words(n), fresh(n), counts(kWords);
    ASSERT_TRUE(h.graph->download(h.state, state.data(), state.size() * 4).is_ok());
    ASSERT_TRUE(h.graph->download(h.words, words.data(), words.size() * 4).is_ok());
    ASSERT_TRUE(h.graph->download(h.fresh, fresh.data(), fresh.size() * 4).is_ok());
    ASSERT_TRUE(h.graph->download(h.counts, counts.data(), kWords * 4).is_ok());
    EXPECT_EQ(counts[kPrev], n);
    uint32_t carried = 0;
    for (uint32_t r = 0; r < n; ++r) {
      ASSERT_EQ(fresh[r], want_fresh[r]) << "frame " << f << " row " << r;
      ASSERT_EQ(words[r], want_words[r]) << "frame " << f << " row " << r;
      for (uint32_t c = 0; c < channels; ++c) ASSERT_EQ(state[r * c4 * 4 + c], want_state[r * channels + c]) << "frame " << f;
      carried += fresh[r] == 0;
    }
    if (f % 2 == 0) {
      EXPECT_EQ(carried, prev.size()) << "rows kept in order carry over in place";
    }
    // Give every row new state for the next frame (as the fusion would).
    std::vector<float> next(size_t(n) * c4 * 4, 0.f);
    prev_state.assign(size_t(n) * channels, 0.f);
    prev_words.assign(n, 0);
    for (uint32_t r = 0; r < n; ++r) {
      for (uint32_t c = 0; c < channels; ++c) {
        const float v = float(rng() % 1000) * 0.25f;
        next[r * c4 * 4 + c] = v;
        prev_state[r * channels + c] = v;
      }
      prev_words[r] = rng() % 50;
    }
    ASSERT_TRUE(h.graph->write(h.state, next.data(), next.size() * 4).is_ok());
    ASSERT_TRUE(h.graph->write(h.words, prev_words.data(), prev_words.size() * 4).is_ok());
    prev = rows;
  }
}

}  // namespace
}  // namespace ep::ops
