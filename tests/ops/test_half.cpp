#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <limits>
#include <random>

#include "embodied/ops/half.h"

namespace ep::ops {
namespace {

TEST(Half, KnownValues) {
  EXPECT_EQ(float_to_half(1.f), 0x3c00);
  EXPECT_EQ(float_to_half(-2.f), 0xc000);
  EXPECT_EQ(float_to_half(65504.f), 0x7bff);             // largest half
  EXPECT_EQ(float_to_half(65519.f), 0x7bff);             // below the halfway point to 65536
  EXPECT_EQ(float_to_half(65520.f), 0x7c00);             // the tie rounds to even: inf
  EXPECT_EQ(float_to_half(1e6f), 0x7c00);
  EXPECT_EQ(float_to_half(-0.f), 0x8000);
  EXPECT_EQ(float_to_half(std::ldexp(1.f, -24)), 0x0001);  // smallest subnormal
  EXPECT_EQ(float_to_half(std::ldexp(1.f, -25)), 0x0000);  // tie between 0 and it: even
  EXPECT_EQ(float_to_half(std::ldexp(3.f, -26)), 0x0001);
  EXPECT_EQ(float_to_half(std::ldexp(1.f, -14)), 0x0400);  // smallest normal
  EXPECT_EQ(float_to_half(1.f + std::ldexp(1.f, -11)), 0x3c00);      // tie: even
  EXPECT_EQ(float_to_half(1.f + 3 * std::ldexp(1.f, -11)), 0x3c02);  // tie: even (up)
  EXPECT_EQ(float_to_half(std::numeric_limits<float>::infinity()), 0x7c00);
  const uint16_t nan = float_to_half(std::numeric_limits<float>::quiet_NaN());
  EXPECT_EQ(nan & 0x7c00, 0x7c00);
  EXPECT_NE(nan & 0x3ff, 0);
}

TEST(Half, EveryHalfRoundTrips) {
  for (uint32_t h = 0; h < 65536; ++h) {
    const float f = half_to_float(uint16_t(h));
    if (std::isnan(f)) {
      EXPECT_EQ(h & 0x7c00u, 0x7c00u);
      continue;
    }
    ASSERT_EQ(float_to_half(f), h) << std::hex << h;
  }
}

// The compiler's half type: Arm's __fp16 on arm64 (GCC 12 has _Float16 in C++ only on x86-64).
#if defined(__ARM_FP16_FORMAT_IEEE)
using CompilerHalf = __fp16;
#else
using CompilerHalf = _Float16;
#endif

// The compiler's own conversion rounds to nearest even as well.
TEST(Half, MatchesTheCompilersConversion) {
  std::mt19937 rng(1);
  for (int i = 0; i < 200000; ++i) {
    float f = std::bit_cast<float>(uint32_t(rng()));
    if (std::isnan(f)) continue;
    if (i % 2) f = std::ldexp(float(rng() % 100000) / 100000.f, int(rng() % 50) - 30);  // the useful range
    const CompilerHalf c = static_cast<CompilerHalf>(f);
    ASSERT_EQ(float_to_half(f), std::bit_cast<uint16_t>(c)) << f;
  }
}

}  // namespace
}  // namespace ep::ops
