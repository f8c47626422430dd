#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "embodied/ops/kernel_map.h"
#include "embodied/ops/sparse_norm.h"
#include "embodied/ops/sparse_pool.h"
#include "support/parity.h"
#include "support/vk_fixture.h"

namespace ep::ops {
namespace {

std::vector<float> pad_rows(const std::vector<float>& v, uint32_t rows, uint32_t c, uint32_t cap) {
  const uint32_t c4 = (c + 3) / 4;
  std::vector<float> out(size_t(cap) * c4 * 4, 0.f);
  for (uint32_t r = 0; r < rows; ++r)
    for (uint32_t i = 0; i < c; ++i) out[size_t(r) * c4 * 4 + i] = v[size_t(r) * c + i];
  return out;
}

std::vector<float> unpad_rows(const std::vector<float>& v, uint32_t rows, uint32_t c) {
  const uint32_t c4 = (c + 3) / 4;
  std::vector<float> out(size_t(rows) * c);
  for (uint32_t r = 0; r < rows; ++r)
    for (uint32_t i = 0; i < c; ++i) out[size_t(r) * c + i] = v[size_t(r) * c4 * 4 + i];
  return out;
}

struct NormCase {
  uint32_t rows, capacity, channels;
  Activation act;
};

class InstanceNormParity : public test::VkTest, public ::testing::WithParamInterface<NormCase> {};

TEST_P(InstanceNormParity, MatchesReference) {
  const NormCase c = GetParam();
  InstanceNormParams p{c.channels, c.capacity, 1, 1e-8f, c.act};
  // Offset data: a large mean makes a naive one-pass variance visibly wrong.
  auto x = test::random_floats(size_t(c.rows) * c.channels, 21, 2.f, 4.f);
  auto w = test::random_floats(c.channels, 22, 0.5f, 2.f), b = test::random_floats(c.channels, 23);
  std::vector<float> want(x.size());
  instance_norm_reference(p, c.rows, x.data(), w.data(), b.data(), want.data());
  std::vector<float> affine(instance_norm_affine_floats(p));
  ASSERT_TRUE(pack_instance_norm_affine(p, w.data(), b.data(), affine).is_ok());
  std::vector<uint32_t> counts = {0, c.rows};
  auto x4 = pad_rows(x, c.rows, c.channels, c.capacity);

  vk::GraphBuilder g(test::device(), test::kernels());
  auto tc = g.tensor("counts", 8, vk::MemoryCategory::kState, counts.data());
  test::GuardedBuffer gx(g, "x", x4.size(), x4.data()), ga(g, "affine", affine.size(), affine.data());
  test::GuardedBuffer gy(g, "y", x4.size());
  auto scratch = g.tensor("scratch", instance_norm_scratch_bytes(p), vk::MemoryCategory::kActivations);
  ASSERT_TRUE(record_instance_norm(g, p, gx.view(), ga.view(), scratch, gy.view(), tc).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());
  auto got = unpad_rows(gy.read(**graph), c.rows, c.channels);
  // fp32 chunked sums against double: ~1e-6 relative on normalised outputs.
  EXPECT_PARITY(got, want, 1e-10, 2e-5);
  EXPECT_TRUE(gy.guards_intact(**graph));
}

INSTANTIATE_TEST_SUITE_P(Ops, InstanceNormParity,
                         ::testing::Values(NormCase{1, 4, 4, Activation::kNone}, NormCase{300, 512, 64, Activation::kRelu},
                                           NormCase{5000, 6000, 12, Activation::kNone},
                                           NormCase{777, 777, 6, Activation::kRelu}));

TEST_F(InstanceNormParity, NoRowsGivesNoOutputAndNoNaN) {
  InstanceNormParams p{8, 64, 1, 1e-8f, Activation::kRelu};
  std::vector<uint32_t> counts = {0, 0};
  std::vector<float> affine(instance_norm_affine_floats(p), 1.f);
  vk::GraphBuilder g(test::device(), test::kernels());
  auto tc = g.tensor("counts", 8, vk::MemoryCategory::kState, counts.data());
  test::GuardedBuffer gx(g, "x", 64 * 8), gy(g, "y", 64 * 8);
  auto ta = g.tensor("affine", affine.size() * 4, vk::MemoryCategory::kState, affine.data());
  auto scratch = g.tensor("scratch", instance_norm_scratch_bytes(p), vk::MemoryCategory::kActivations);
  ASSERT_TRUE(record_instance_norm(g, p, gx.view(), ta, scratch, gy.view(), tc).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value());
  ASSERT_TRUE((*graph)->run(0).is_ok());
  EXPECT_TRUE(gy.guards_intact(**graph));
}

class SparseMaxPoolParity : public test::VkTest {};

TEST_F(SparseMaxPoolParity, MatchesReferenceWithMissingChildren) {
  const uint32_t rows_in = 500, rows_out = 130, cap = 160, c = 12, K = 8;
  std::mt19937 rng(3);
  std::vector<uint32_t> nbr(size_t(cap) * K, kNoRow);
  for (uint32_t o = 0; o < rows_out; ++o)
    for (uint32_t k = 0; k < K; ++k)
      if (rng() % 3 == 0 || k == o % K) nbr[o * K + k] = rng() % rows_in;
  nbr[5 * K + 5] = kNoRow;
  for (uint32_t k = 0; k < K; ++k) nbr[7 * K + k] = kNoRow;  // a row with no children -> 0
  auto x = test::random_floats(size_t(rows_in) * c, 8, -3.f, 1.f);  // mostly negative: max must not start at 0
  SparseMaxPoolParams p{K, c, cap, 1};
  std::vector<float> want(size_t(rows_out) * c);
  sparse_max_pool_reference(p, std::span<const uint32_t>(nbr.data(), size_t(rows_out) * K), x.data(), want.data());
  std::vector<uint32_t> counts = {0, rows_out};
  auto x4 = pad_rows(x, rows_in, c, rows_in);
  vk::GraphBuilder g(test::device(), test::kernels());
  auto tc = g.tensor("counts", 8, vk::MemoryCategory::kState, counts.data());
  auto tn = g.tensor("nbr", nbr.size() * 4, vk::MemoryCategory::kState, nbr.data());
  test::GuardedBuffer gx(g, "x", x4.size(), x4.data()), gy(g, "y", size_t(cap) * 12);
  ASSERT_TRUE(record_sparse_max_pool(g, p, gx.view(), tn, gy.view(), tc).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());
  auto got = unpad_rows(gy.read(**graph), rows_out, c);
  EXPECT_PARITY(got, want, 0.0, 0.0);  // max is exact
  EXPECT_TRUE(gy.guards_intact(**graph));
}

}  // namespace
}  // namespace ep::ops
