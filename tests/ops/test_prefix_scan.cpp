#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <vector>

#include "embodied/ops/prefix_scan.h"
#include "support/vk_fixture.h"

namespace ep::ops {
namespace {

struct ScanCase {
  uint32_t capacity, count;
};

class PrefixScanParity : public test::VkTest, public ::testing::WithParamInterface<ScanCase> {};

TEST_P(PrefixScanParity, MatchesReferenceUpToTheDeviceCount) {
  const ScanCase c = GetParam();
  std::mt19937 rng(c.capacity + c.count);
  std::vector<uint32_t> values(c.capacity);
  for (uint32_t& v : values) v = rng() % 5;
  constexpr uint32_t kSentinel = 0xdeadbeefu;
  std::vector<uint32_t> out_init(c.capacity + 64, kSentinel);
  std::vector<uint32_t> counts = {7, c.count, 0, 9};  // count at [1], total to [2]

  vk::GraphBuilder g(test::device(), test::kernels());
  auto tv = g.tensor("values", c.capacity * 4, vk::MemoryCategory::kState, values.data());
  auto to = g.tensor("out", out_init.size() * 4, vk::MemoryCategory::kState, out_init.data());
  auto ts = g.tensor("scratch", prefix_scan_scratch_bytes(c.capacity), vk::MemoryCategory::kActivations);
  auto tc = g.tensor("counts", counts.size() * 4, vk::MemoryCategory::kState, counts.data());
  auto targs = g.tensor("args", 12, vk::MemoryCategory::kState);
  ASSERT_TRUE(record_prefix_scan(g, c.capacity, tv, to, ts, tc, 1, 2).is_ok());
  ASSERT_TRUE(record_indirect_args(g, tc, 1, 64, c.capacity, targs).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());

  std::vector<uint32_t> got(out_init.size()), got_counts(4), args(3);
  ASSERT_TRUE((*graph)->download(to, got.data(), got.size() * 4).is_ok());
  ASSERT_TRUE((*graph)->download(tc, got_counts.data(), 16).is_ok());
  ASSERT_TRUE((*graph)->download(targs, args.data(), 12).is_ok());
  const uint32_t n = std::min(c.count, c.capacity);
  std::vector<uint32_t> want(n);
  uint32_t total = 0;
  prefix_scan_reference(values.data(), n, want.data(), &total);
  for (uint32_t i = 0; i < n; ++i) ASSERT_EQ(got[i], want[i]) << "at " << i;
  for (size_t i = n; i < got.size(); ++i) ASSERT_EQ(got[i], kSentinel) << "wrote past the count at " << i;
  EXPECT_EQ(got_counts[2], total);
  EXPECT_EQ(got_counts[0], 7u);
  EXPECT_EQ(got_counts[3], 9u);
  EXPECT_EQ(args[0], (n + 63) / 64);
  EXPECT_EQ(args[2], 1u);
}

// One dispatch writes an argument triple per counter (the gather-GEMM sparse convolution's 27
// offsets): 40 counters cross a workgroup of 32; empty, over-capacity and y-folded counts; the
// words after the last triple stay untouched.
class IndirectArgs : public test::VkTest {};

TEST_F(IndirectArgs, BatchedEntriesMatchOneTriplePerCounter) {
  const uint32_t entries = 40, first = 3, per_group = 256, capacity = 20000000, groups_z = 5;
  std::vector<uint32_t> counts(first + entries + 1, 7);
  std::mt19937 rng(11);
  for (uint32_t e = 0; e < entries; ++e) counts[first + e] = rng() % 100000;
  counts[first + 0] = 0;
  counts[first + 1] = 1;
  counts[first + 2] = capacity + 5;         // clamped to the capacity, folded into y
  counts[first + 39] = 65535u * per_group;  // exactly the x limit
  const uint32_t kSentinel = 0xA5A5A5A5u;
  std::vector<uint32_t> init((entries + 2) * 3, kSentinel);
  vk::GraphBuilder g(test::device(), test::kernels());
  auto tc = g.tensor("counts", counts.size() * 4, vk::MemoryCategory::kState, counts.data());
  auto targs = g.tensor("args", init.size() * 4, vk::MemoryCategory::kState, init.data());
  ASSERT_TRUE(record_indirect_args(g, tc, first, per_group, capacity, targs, groups_z, entries).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());
  std::vector<uint32_t> got(init.size());
  ASSERT_TRUE((*graph)->download(targs, got.data(), got.size() * 4).is_ok());
  for (uint32_t e = 0; e < entries; ++e) {
    const uint32_t n = std::min(counts[first + e], capacity);
    uint32_t x = (n + per_group - 1) / per_group, y = 1;
    if (x > 65535u) {
      y = (x + 65534u) / 65535u;
      x = (x + y - 1) / y;
    }
    EXPECT_EQ(got[3 * e], x) << "entry " << e;
    EXPECT_EQ(got[3 * e + 1], x == 0 ? 0u : y) << "entry " << e;
    EXPECT_EQ(got[3 * e + 2], groups_z) << "entry " << e;
    EXPECT_GE(uint64_t(x) * y * per_group, n) << "entry " << e;
  }
  for (size_t i = entries * 3; i < got.size(); ++i) EXPECT_EQ(got[i], kSentinel) << "wrote past the entries at " << i;
  EXPECT_FALSE(record_indirect_args(g, tc, first, per_group, capacity, targs, groups_z, 0).is_ok());
}

INSTANTIATE_TEST_SUITE_P(Ops, PrefixScanParity,
                         ::testing::Values(ScanCase{1, 1}, ScanCase{1000, 0}, ScanCase{1000, 999}, ScanCase{4096, 4096},
                                           ScanCase{5000, 4097}, ScanCase{300000, 299999}, ScanCase{2000, 5000}));

}  // namespace
}  // namespace ep::ops
