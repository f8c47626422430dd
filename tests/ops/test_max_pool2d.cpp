#include <gtest/gtest.h>

#include "embodied/ops/max_pool2d.h"
#include "support/parity.h"
#include "support/vk_fixture.h"

namespace ep::ops {
namespace {

using test::GuardedBuffer;

struct Case {
  const char* name;
  MaxPool2dParams p;
  float lo, hi;  // input range; all-negative inputs catch padding that acts as 0
};

MaxPool2dParams pool(uint32_t n, uint32_t c, uint32_t h, uint32_t w, uint32_t k, uint32_t s, uint32_t pad) {
  return {n, c, h, w, k, k, s, s, pad, pad};
}

void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

class MaxPool2dParity : public test::VkTest, public ::testing::WithParamInterface<Case> {};

TEST_P(MaxPool2dParity, MatchesReference) {
  const MaxPool2dParams p = GetParam().p;
  ASSERT_TRUE(validate(p).is_ok());
  auto in = test::random_floats(p.in_floats(), 7, GetParam().lo, GetParam().hi);
  vk::GraphBuilder g(test::device(), test::kernels());
  GuardedBuffer gi(g, "in", in.size(), in.data()), go(g, "out", p.out_floats());
  ASSERT_TRUE(record_max_pool2d(g, p, gi.view(), go.view()).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());
  std::vector<float> want(p.out_floats());
  max_pool2d_reference(p, in.data(), want.data());
  // Tolerance: exact; a max selects one input value.
  EXPECT_PARITY(go.read(**graph), want, 0.0, 0.0);
  EXPECT_TRUE(go.guards_intact(**graph));
}

INSTANTIATE_TEST_SUITE_P(
    Ops, MaxPool2dParity,
    ::testing::Values(Case{"odd7x9", pool(1, 4, 7, 9, 3, 2, 1), -3.f, 3.f},      // odd: 7x9 -> 4x5
                      Case{"batch_negative", pool(2, 8, 7, 9, 3, 2, 1), -3.f, -1.f},     // batch, all negative
                      Case{"stem240", pool(1, 4, 240, 240, 3, 2, 1), -3.f, 3.f},  // ResNet stem size -> 120x120
                      Case{"odd13x11_c12", pool(3, 12, 13, 11, 3, 2, 1), -5.f, -0.5f},
                      Case{"k2s2", pool(1, 4, 10, 10, 2, 2, 0), -1.f, 1.f},
                      Case{"k3s1", pool(2, 4, 5, 6, 3, 1, 1), -2.f, -1.f},
                      Case{"window3x2", MaxPool2dParams{1, 8, 9, 8, 3, 2, 2, 1, 1, 0}, -2.f, -1.f}),  // non-square
    [](const ::testing::TestParamInfo<Case>& i) { return std::string(i.param.name); });

TEST(MaxPool2dShapes, OutputSizes) {
  EXPECT_EQ(pool(1, 4, 7, 9, 3, 2, 1).out_h(), 4u);
  EXPECT_EQ(pool(1, 4, 7, 9, 3, 2, 1).out_w(), 5u);
  EXPECT_EQ(pool(1, 4, 240, 240, 3, 2, 1).out_h(), 120u);
}

TEST(MaxPool2dValidation, RejectsBadParameters) {
  EXPECT_EQ(validate(pool(1, 6, 8, 8, 3, 2, 1)).code(), StatusCode::kInvalidArgument);  // channels % 4
  EXPECT_EQ(validate(pool(1, 4, 8, 8, 3, 2, 2)).code(), StatusCode::kInvalidArgument);  // pad > kernel / 2
  EXPECT_EQ(validate(pool(1, 4, 8, 8, 3, 0, 1)).code(), StatusCode::kInvalidArgument);  // stride 0
  EXPECT_EQ(validate(pool(1, 4, 1, 1, 5, 1, 1)).code(), StatusCode::kInvalidArgument);  // image < kernel
}

}  // namespace
}  // namespace ep::ops
