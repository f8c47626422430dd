#include <gtest/gtest.h>

#include "embodied/ops/elementwise.h"
#include "support/parity.h"
#include "support/vk_fixture.h"

namespace ep::ops {
namespace {

using test::GuardedBuffer;

struct Case {
  ElementwiseOp op;
  Activation act;
  uint32_t count;
  uint32_t channels;
};

class ElementwiseParity : public test::VkTest, public ::testing::WithParamInterface<Case> {};

TEST_P(ElementwiseParity, MatchesReference) {
  const Case c = GetParam();
  ElementwiseParams p{c.op, c.act, c.count, c.channels};
  auto a = test::random_floats(c.count, 1, -3.f, 3.f);
  const size_t nb = c.op == ElementwiseOp::kScaleShift ? 2 * c.channels : c.count;
  auto b = test::random_floats(nb, 2, -2.f, 2.f);
  vk::GraphBuilder g(test::device(), test::kernels());
  GuardedBuffer ga(g, "a", a.size(), a.data()), gb(g, "b", b.size(), b.data()), go(g, "out", c.count);
  ASSERT_TRUE(record_elementwise(g, p, ga.view(), c.op == ElementwiseOp::kCopy ? vk::View() : gb.view(), go.view()).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());
  std::vector<float> want(c.count);
  elementwise_reference(p, a.data(), b.data(), want.data());
  // Tolerance: fp32 elementwise; exp/erf in GLSL differ from libm by a few ulp.
  EXPECT_PARITY(go.read(**graph), want, 1e-12, 2e-6);
  EXPECT_TRUE(go.guards_intact(**graph));
}

INSTANTIATE_TEST_SUITE_P(
    Ops, ElementwiseParity,
    ::testing::Values(Case{ElementwiseOp::kAdd, Activation::kNone, 4, 0}, Case{ElementwiseOp::kAdd, Activation::kRelu, 1000, 0},
                      Case{ElementwiseOp::kMul, Activation::kNone, 4092, 0},
                      Case{ElementwiseOp::kCopy, Activation::kElu, 260, 0},
                      Case{ElementwiseOp::kCopy, Activation::kGelu, 8196, 0},
                      Case{ElementwiseOp::kCopy, Activation::kSigmoid, 68, 0},
                      Case{ElementwiseOp::kScaleShift, Activation::kRelu, 12 * 37, 12}));

}  // namespace
}  // namespace ep::ops
