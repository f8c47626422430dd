#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "embodied/plan/lifetime_planner.h"

namespace ep::plan {
namespace {

TEST(Planner, ReusesMemoryOfDeadBuffers) {
  // A chain a -> b -> c -> d: only neighbours are alive together, so two slots suffice.
  std::vector<BufferRequest> r = {{1000, 0, 1}, {1000, 1, 2}, {1000, 2, 3}, {1000, 3, 4}};
  auto p = plan_greedy_by_size(r, 256);
  ASSERT_TRUE(p.has_value());
  EXPECT_TRUE(plan_is_valid(r, *p));
  EXPECT_EQ(p->arena_bytes, 2 * 1024u);
  EXPECT_EQ(p->naive_bytes, 4 * 1024u);
}

TEST(Planner, PlacesLargestFirstAndFillsGaps) {
  std::vector<BufferRequest> r = {{100, 0, 5}, {5000, 1, 2}, {4000, 3, 4}, {900, 1, 4}};
  auto p = plan_greedy_by_size(r, 64);
  ASSERT_TRUE(p.has_value());
  EXPECT_TRUE(plan_is_valid(r, *p));
  EXPECT_EQ(p->offsets[1], 0u);     // largest at the bottom
  EXPECT_EQ(p->offsets[2], 0u);     // reuses it once it is dead
  EXPECT_EQ(p->arena_bytes, 5056u + 960u + 128u);
}

TEST(Planner, RandomGraphsNeverOverlap) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<BufferRequest> r(1 + rng() % 40);
    for (auto& b : r) {
      b.bytes = 1 + rng() % 100000;
      b.first_use = static_cast<int>(rng() % 50);
      b.last_use = b.first_use + static_cast<int>(rng() % 10);
    }
    auto p = plan_greedy_by_size(r, 256);
    ASSERT_TRUE(p.has_value());
    ASSERT_TRUE(plan_is_valid(r, *p)) << "trial " << trial;
    EXPECT_LE(p->arena_bytes, p->naive_bytes);
  }
}

TEST(Planner, RejectsBadInput) {
  std::vector<BufferRequest> r = {{10, 3, 1}};
  EXPECT_FALSE(plan_greedy_by_size(r, 256).has_value());
  EXPECT_FALSE(plan_greedy_by_size({}, 3).has_value());
}

}  // namespace
}  // namespace ep::plan
