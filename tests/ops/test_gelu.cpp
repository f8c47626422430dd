// GELU (exact erf form, as RoBERTa's and the decoder's feed-forward use it) through the
// elementwise family: kCopy with Activation::kGelu, against std::erf.
#include <gtest/gtest.h>

#include <cmath>

#include "embodied/ops/elementwise.h"
#include "support/parity.h"
#include "support/vk_fixture.h"

namespace ep::ops {
namespace {

using test::GuardedBuffer;

std::vector<float> gelu_on_device(const std::vector<float>& x, bool* guards_ok) {
  ElementwiseParams p{ElementwiseOp::kCopy, Activation::kGelu, uint32_t(x.size()), 0};
  vk::GraphBuilder g(test::device(), test::kernels());
  GuardedBuffer gi(g, "x", x.size(), x.data()), go(g, "out", x.size());
  EXPECT_TRUE(record_elementwise(g, p, gi.view(), vk::View(), go.view()).is_ok());
  auto graph = g.build();
  EXPECT_TRUE(graph.has_value());
  if (!graph) return {};
  EXPECT_TRUE((*graph)->run(0).is_ok());
  *guards_ok = go.guards_intact(**graph);
  return go.read(**graph);
}

class GeluParity : public test::VkTest {};

// Pre-activations of a transformer feed-forward: mostly within +-6, tails to +-20 and beyond.
TEST_F(GeluParity, RealisticRange) {
  auto x = test::random_floats(4096, 21, -6.f, 6.f);
  const float special[] = {0.f, 1e-3f, -1e-3f, 0.5f, -0.5f, 1.f, -1.f, 3.f, -3.f, 8.f, -8.f, 20.f, -20.f, -40.f, 60.f, -1e-30f};
  x.insert(x.end(), std::begin(special), std::end(special));
  bool guards = false;
  auto got = gelu_on_device(x, &guards);
  std::vector<float> want(x.size());
  for (size_t i = 0; i < x.size(); ++i) want[i] = 0.5f * x[i] * (1.f + std::erf(x[i] * 0.70710678118654752f));
  // Tolerance: the shader's erf (Abramowitz-Stegun 7.1.26) is within 1.5e-7 of erf, so
  // |error| <= 0.5 |x| 1.5e-7 plus rounding: 1e-6 over |x| <= 6, 1e-5 out to 60.
  EXPECT_PARITY(got, want, 1e-13, 1e-5);
  std::vector<float> got_core(got.begin(), got.begin() + 4096), want_core(want.begin(), want.begin() + 4096);
  EXPECT_PARITY(got_core, want_core, 1e-13, 1e-6);
  EXPECT_TRUE(guards);
  EXPECT_EQ(got[got.size() - 4], 0.f) << "gelu(-40) must vanish, not turn NaN";
}

}  // namespace
}  // namespace ep::ops
