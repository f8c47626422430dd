#include <gtest/gtest.h>

#include <cstdint>

#include "embodied/core/host_arena.h"

namespace ep {
namespace {

TEST(HostArena, AllocatesAlignedUntilFullThenRefuses) {
  auto arena = HostArena::create(1024, 256);
  ASSERT_TRUE(arena.has_value());
  auto a = arena->allocate(100, 64, "a");
  ASSERT_TRUE(a.has_value());
  EXPECT_EQ(reinterpret_cast<uintptr_t>(*a) % 64, 0u);
  auto b = arena->allocate_array<double>(10, "b");
  ASSERT_TRUE(b.has_value());
  EXPECT_EQ(b->size(), 10u);
  auto too_big = arena->allocate(2000, 16, "too big");
  EXPECT_EQ(too_big.status().code(), StatusCode::kCapacityExceeded);
  EXPECT_NE(std::string(too_big.status().message()).find("too big"), std::string::npos);
}

TEST(HostArena, RefusesPersistentAllocationAfterSeal) {
  auto arena = HostArena::create(1024, 256);
  ASSERT_TRUE(arena.has_value());
  arena->seal();
  auto late = arena->allocate(16, 16, "late");
  EXPECT_EQ(late.status().code(), StatusCode::kFailedPrecondition);
}

TEST(HostArena, ScratchIsReleasedToAMark) {
  auto arena = HostArena::create(64, 256);
  ASSERT_TRUE(arena.has_value());
  arena->seal();
  auto mark = arena->scratch_mark();
  ASSERT_TRUE(arena->scratch(200, 16, "s1").has_value());
  EXPECT_FALSE(arena->scratch(100, 16, "s2").has_value());
  arena->scratch_release(mark);
  EXPECT_TRUE(arena->scratch(100, 16, "s3").has_value());
  EXPECT_EQ(arena->scratch_high_water(), 200u);
}

}  // namespace
}  // namespace ep
