#include <gtest/gtest.h>

#include <string>

#include "embodied/ops/upsample_add.h"
#include "support/parity.h"
#include "support/vk_fixture.h"

namespace ep::ops {
namespace {

using test::GuardedBuffer;

struct Case {
  const char* name;
  UpsampleAddParams p;
  bool in_place;  // out is lateral itself
};
void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

class UpsampleAddParity : public test::VkTest, public ::testing::WithParamInterface<Case> {};

TEST_P(UpsampleAddParity, MatchesReference) {
  const Case c = GetParam();
  const UpsampleAddParams& p = c.p;
  auto coarse = test::random_floats(p.coarse_floats(), 3, -2.f, 2.f);
  auto lateral = test::random_floats(p.out_floats(), 4, -2.f, 2.f);
  vk::GraphBuilder g(test::device(), test::kernels());
  GuardedBuffer gc(g, "coarse", coarse.size(), coarse.data()), gl(g, "lateral", lateral.size(), lateral.data());
  GuardedBuffer go(g, "out", p.out_floats());
  const GuardedBuffer& result = c.in_place ? gl : go;
  ASSERT_TRUE(record_upsample_add(g, p, gc.view(), gl.view(), result.view()).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());
  std::vector<float> want(p.out_floats());
  upsample_add_reference(p, coarse.data(), lateral.data(), want.data());
  // Tolerance: exact; one fp32 addition of the same two values.
  EXPECT_PARITY(result.read(**graph), want, 0.0, 0.0);
  EXPECT_TRUE(result.guards_intact(**graph));
  EXPECT_TRUE(gc.guards_intact(**graph));
}

INSTANTIATE_TEST_SUITE_P(
    Ops, UpsampleAddParity,
    ::testing::Values(Case{"fpn2x_15to30", {1, 8, 15, 15, 30, 30}, false},
                      Case{"fpn2x_in_place", {1, 4, 15, 15, 30, 30}, true},
                      Case{"odd_4x5_to_7x9", {2, 4, 4, 5, 7, 9}, false},
                      Case{"odd_7x9_to_13x17", {3, 12, 7, 9, 13, 17}, false},
                      Case{"torch_rounding_62to14_60to106", {1, 4, 62, 60, 14, 106}, false},
                      Case{"same_size", {1, 4, 5, 3, 5, 3}, false},
                      Case{"from_1x1", {2, 8, 1, 1, 3, 5}, true}),
    [](const ::testing::TestParamInfo<Case>& i) { return std::string(i.param.name); });

TEST(UpsampleAddIndex, MatchesTorchWhereTheExactRatioDiffers) {
  // Values from torch 1.13 F.interpolate(mode='nearest'); floor(d * in / out) gives 31, 30, 13.
  EXPECT_EQ(nearest_source_index(7, 62, 14), 30u);
  EXPECT_EQ(nearest_source_index(53, 60, 106), 29u);
  EXPECT_EQ(nearest_source_index(11, 65, 55), 12u);
  EXPECT_EQ(nearest_source_index(29, 15, 30), 14u);
  EXPECT_EQ(nearest_source_index(6, 4, 7), 3u);
}

TEST(UpsampleAddValidation, RejectsBadParameters) {
  EXPECT_EQ(validate(UpsampleAddParams{1, 6, 2, 2, 4, 4}).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(validate(UpsampleAddParams{1, 4, 0, 2, 4, 4}).code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(validate(UpsampleAddParams{1, 4, 2, 2, 4, 4}).is_ok());
}

}  // namespace
}  // namespace ep::ops
