#include <gtest/gtest.h>

#include <string>

#include "embodied/ops/layer_norm.h"
#include "support/parity.h"
#include "support/vk_fixture.h"

namespace ep::ops {
namespace {

using test::GuardedBuffer;

struct Case {
  const char* name;
  LayerNormParams p;
  float offset;  // added to every input: a large mean tests the two-pass variance
  bool in_place = false;
};
void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

LayerNormParams ln(uint32_t rows, uint32_t channels, float eps = 1e-5f, uint32_t stride = 0) {
  LayerNormParams p;
  p.rows = rows, p.channels = channels, p.eps = eps, p.stride = stride;
  return p;
}

class LayerNormParity : public test::VkTest, public ::testing::WithParamInterface<Case> {};

TEST_P(LayerNormParity, MatchesReference) {
  const Case c = GetParam();
  const LayerNormParams& p = c.p;
  ASSERT_TRUE(validate(p).is_ok());
  auto in = test::random_floats(p.floats(), 6, -2.f, 2.f);
  for (float& v : in) v += c.offset;
  auto params = test::random_floats(2 * p.channels, 7, -1.5f, 1.5f);  // weight, then bias
  std::vector<float> zeros(p.floats(), 0.f);
  vk::GraphBuilder g(test::device(), test::kernels());
  GuardedBuffer gi(g, "in", in.size(), in.data()), gp(g, "params", params.size(), params.data());
  GuardedBuffer go(g, "out", zeros.size(), zeros.data());
  const GuardedBuffer& result = c.in_place ? gi : go;
  ASSERT_TRUE(record_layer_norm(g, p, gi.view(), gp.view(), result.view()).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());
  std::vector<float> want = c.in_place ? in : zeros;
  layer_norm_reference(p, in.data(), params.data(), params.data() + p.channels, want.data());
  // Tolerance: fp32 row sums against a double reference; outputs reach about +-6, and a mean of
  // 100 costs a few more ulp of it.
  EXPECT_PARITY(result.read(**graph), want, 1e-11, c.offset > 10 ? 4e-5 : 1e-5);
  EXPECT_TRUE(result.guards_intact(**graph));
}

INSTANTIATE_TEST_SUITE_P(Ops, LayerNormParity,
                         ::testing::Values(Case{"roberta_width_odd_rows", ln(7, 768), 0.f},
                                           Case{"one_row_of_4", ln(1, 4), 0.f},
                                           Case{"decoder_width", ln(33, 256), 0.5f},
                                           Case{"large_mean", ln(9, 256), 100.f},
                                           Case{"strided_rows", ln(5, 256, 1e-5f, 260), 0.f},
                                           Case{"tiny_eps", ln(3, 12, 1e-12f), 0.f},
                                           Case{"in_place", ln(11, 68), -1.f, true}),
                         [](const ::testing::TestParamInfo<Case>& i) { return std::string(i.param.name); });

TEST(LayerNormValidation, RejectsBadParameters) {
  EXPECT_EQ(validate(ln(2, 6)).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(validate(ln(0, 8)).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(validate(ln(2, 8, 0.f)).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(validate(ln(2, 8, 1e-5f, 10)).code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(validate(ln(2, 8)).is_ok());
}

}  // namespace
}  // namespace ep::ops
