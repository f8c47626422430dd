#include <gtest/gtest.h>

#include <random>
#include <string>

#include "embodied/ops/preprocess.h"
#include "support/parity.h"
#include "support/vk_fixture.h"

namespace ep::ops {
namespace {

using test::GuardedBuffer;

struct Case {
  const char* name;
  uint32_t views, height, width;
};
void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

std::vector<uint8_t> random_bytes(size_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::vector<uint8_t> v(n);
  for (auto& b : v) b = static_cast<uint8_t>(rng() & 0xff);
  if (n >= 6) v[0] = 0, v[1] = 255, v[n - 1] = 255, v[n - 2] = 0;  // both ends of the range
  return v;
}

class PreprocessParity : public test::VkTest, public ::testing::WithParamInterface<Case> {};

TEST_P(PreprocessParity, MatchesReference) {
  const Case c = GetParam();
  PreprocessParams p;
  p.views = c.views, p.height = c.height, p.width = c.width;
  auto bgr = random_bytes(p.pixels() * 3, 11);
  std::vector<uint8_t> padded(p.bgr_bytes(), 0xee);  // junk past the last pixel must be ignored
  std::copy(bgr.begin(), bgr.end(), padded.begin());
  vk::GraphBuilder g(test::device(), test::kernels());
  vk::TensorId in = g.tensor("bgr", padded.size(), vk::MemoryCategory::kStaging, padded.data());
  GuardedBuffer go(g, "out", p.out_floats());
  ASSERT_TRUE(record_preprocess(g, p, in, go.view()).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());
  std::vector<float> want(p.out_floats());
  preprocess_reference(p, bgr.data(), want.data());
  // Tolerance: GLSL division may be 2.5 ulp off the correctly rounded one; |out| < 2.7.
  EXPECT_PARITY(go.read(**graph), want, 1e-13, 1e-6);
  EXPECT_TRUE(go.guards_intact(**graph));
}

INSTANTIATE_TEST_SUITE_P(Ops, PreprocessParity,
                         ::testing::Values(Case{"one_pixel", 1, 1, 1}, Case{"odd_7x9", 1, 7, 9}, Case{"odd_3x5", 1, 3, 5},
                                           Case{"resized_480", 1, 480, 480}, Case{"three_views_5x7", 3, 5, 7},
                                           Case{"two_views_odd_13x11", 2, 13, 11}),
                         [](const ::testing::TestParamInfo<Case>& i) { return std::string(i.param.name); });

TEST(PreprocessReference, SwapsToRgbAndNormalises) {
  PreprocessParams p;
  p.height = 1, p.width = 1;
  const uint8_t bgr[3] = {10, 20, 200};
  float out[4];
  preprocess_reference(p, bgr, out);
  EXPECT_FLOAT_EQ(out[0], (200.f - 123.675f) / 58.395f);
  EXPECT_FLOAT_EQ(out[1], (20.f - 116.28f) / 57.12f);
  EXPECT_FLOAT_EQ(out[2], (10.f - 103.53f) / 57.375f);
  EXPECT_EQ(out[3], 0.f);
}

TEST(PreprocessValidation, RejectsBadParameters) {
  PreprocessParams p;
  EXPECT_EQ(validate(p).code(), StatusCode::kInvalidArgument);  // 0 x 0
  p.height = p.width = 4;
  EXPECT_TRUE(validate(p).is_ok());
  p.std[1] = 0.f;
  EXPECT_EQ(validate(p).code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace ep::ops
