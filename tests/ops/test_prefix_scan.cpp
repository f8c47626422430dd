#include <gtest/gtest.h>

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

INSTANTIATE_TEST_SUITE_P(Ops, PrefixScanParity,
                         ::testing::Values(ScanCase{1, 1}, ScanCase{1000, 0}, ScanCase{1000, 999}, ScanCase{4096, 4096},
                                           ScanCase{5000, 4097}, ScanCase{300000, 299999}, ScanCase{2000, 5000}));

}  // namespace
}  // namespace ep::ops
