#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "embodied/ops/softmax.h"
#include "support/parity.h"
#include "support/vk_fixture.h"

namespace ep::ops {
namespace {

using test::GuardedBuffer;

constexpr float kNegInf = -std::numeric_limits<float>::infinity();

enum class MaskKind { kNone, kKeyPadding, kCausal, kRowFullyMasked };

struct Case {
  const char* name;
  SoftmaxParams p;
  MaskKind mask;
  float range;  // inputs uniform in [-range, range]
  bool in_place = false;
};
void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

std::vector<float> make_mask(const Case& c) {
  const SoftmaxParams& p = c.p;
  std::vector<float> m(uint64_t(p.mask_rows) * p.length, 0.f);
  auto some = test::random_floats(m.size(), 9, -1.f, 1.f);
  for (uint32_t r = 0; r < p.mask_rows; ++r) {
    for (uint32_t j = 0; j < p.length; ++j) {
      float& v = m[uint64_t(r) * p.length + j];
      switch (c.mask) {
        case MaskKind::kKeyPadding: v = j + 3 >= p.length ? kNegInf : some[j]; break;  // last 3 keys are padding
        case MaskKind::kCausal: v = j > r ? kNegInf : 0.f; break;
        case MaskKind::kRowFullyMasked: v = r == 1 ? kNegInf : (j % 2 ? kNegInf : 0.f); break;
        case MaskKind::kNone: break;
      }
    }
  }
  return m;
}

class SoftmaxParity : public test::VkTest, public ::testing::WithParamInterface<Case> {};

TEST_P(SoftmaxParity, MatchesReference) {
  const Case c = GetParam();
  const SoftmaxParams& p = c.p;
  ASSERT_TRUE(validate(p).is_ok());
  auto in = test::random_floats(p.floats(), 5, -c.range, c.range);
  auto mask = make_mask(c);
  std::vector<float> zeros(p.floats(), 0.f);
  vk::GraphBuilder g(test::device(), test::kernels());
  GuardedBuffer gi(g, "in", in.size(), in.data()), gm(g, "mask", mask.size(), mask.data()), go(g, "out", zeros.size(), zeros.data());
  const GuardedBuffer& result = c.in_place ? gi : go;
  ASSERT_TRUE(record_softmax(g, p, gi.view(), gm.view(), result.view()).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());
  std::vector<float> want = c.in_place ? in : zeros;  // gaps between strided rows stay as they were
  softmax_reference(p, in.data(), mask.data(), want.data());
  // Tolerance: outputs in [0, 1]; GLSL exp is a few ulp from the double reference.
  EXPECT_PARITY(result.read(**graph), want, 1e-11, 1e-6);
  EXPECT_TRUE(result.guards_intact(**graph));
}

SoftmaxParams sm(uint32_t rows, uint32_t length, float scale = 1.f, bool mask = false, uint32_t mask_rows = 1,
                 uint32_t stride = 0) {
  SoftmaxParams p;
  p.rows = rows, p.length = length, p.scale = scale, p.mask = mask, p.mask_rows = mask_rows, p.stride = stride;
  return p;
}

const std::vector<Case> kCases = {Case{"odd_7x13", sm(7, 13), MaskKind::kNone, 3.f},
                      Case{"large_logits_need_max", sm(5, 40), MaskKind::kNone, 200.f},
                      Case{"key_padding_scaled", sm(33, 256, 0.125f, true, 1), MaskKind::kKeyPadding, 8.f},
                      Case{"causal_per_head", sm(24, 12, 1.f, true, 12), MaskKind::kCausal, 4.f},
                      Case{"row_fully_masked_gives_zeros", sm(6, 9, 1.f, true, 3), MaskKind::kRowFullyMasked, 2.f},
                      Case{"strided_rows", sm(5, 10, 1.f, false, 1, 12), MaskKind::kNone, 2.f},
                      Case{"in_place", sm(9, 31, 0.5f, true, 1), MaskKind::kKeyPadding, 5.f, true},
                      Case{"one_element", sm(3, 1), MaskKind::kNone, 1.f},
                      Case{"rows_past_one_grid_row", sm(70, 37, 1.f, true, 1), MaskKind::kKeyPadding, 3.f}};

// Both variants in every run, whatever the device's profile picks.
std::vector<Case> with_variant(SoftmaxParams::Variant v) {
  std::vector<Case> out = kCases;
  for (Case& c : out) c.p.variant = v;
  return out;
}
auto case_name = [](const ::testing::TestParamInfo<Case>& i) { return std::string(i.param.name); };
INSTANTIATE_TEST_SUITE_P(Ops, SoftmaxParity, ::testing::ValuesIn(with_variant(SoftmaxParams::Variant::kRow)), case_name);
INSTANTIATE_TEST_SUITE_P(Subgroup, SoftmaxParity, ::testing::ValuesIn(with_variant(SoftmaxParams::Variant::kSubgroup)),
                         case_name);

TEST(SoftmaxReference, FullyMaskedRowIsZeroAndRowsSumToOne) {
  SoftmaxParams p = sm(2, 3, 1.f, true, 2);
  const float in[6] = {1, 2, 3, 4, 5, 6};
  const float mask[6] = {0, kNegInf, 0, kNegInf, kNegInf, kNegInf};
  float out[6];
  softmax_reference(p, in, mask, out);
  EXPECT_NEAR(out[0] + out[1] + out[2], 1.f, 1e-6f);
  EXPECT_EQ(out[1], 0.f);
  for (int j = 3; j < 6; ++j) EXPECT_EQ(out[j], 0.f);
}

TEST(SoftmaxValidation, RejectsBadParameters) {
  EXPECT_EQ(validate(sm(0, 4)).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(validate(sm(2, 4, 1.f, false, 1, 3)).code(), StatusCode::kInvalidArgument);  // stride < length
  EXPECT_EQ(validate(sm(2, 4, 1.f, true, 0)).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(validate(sm(2, 4, std::numeric_limits<float>::infinity())).code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace ep::ops
