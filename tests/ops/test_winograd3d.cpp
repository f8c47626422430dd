// Winograd F(2x2x2, 3x3x3) against its scalar reference (the algorithm from the packed weights,
// in double) and that reference against the direct convolution's: odd sizes and channels, every
// GEMM tile, fp16 weight storage, both residual modes, and the transformed volumes and weights
// split over several bindings.
#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

#include "embodied/ops/conv2d.h"
#include "embodied/ops/half.h"
#include "embodied/ops/winograd3d.h"
#include "ops/volume_conv.h"
#include "support/parity.h"
#include "support/vk_fixture.h"

namespace ep::ops {
namespace {

// Winograd F(2x2x2, 3x3x3) computes 3x3x3 kernels at stride 1, pad 1.
Conv3dShape shape(uint32_t cin, uint32_t x, uint32_t y, uint32_t z, uint32_t cout) {
  return test::volume_shape(cin, x, y, z, cout, 3, 1, 1);
}

using Case = test::PlannedCase;
using Result = test::PlannedRun;

const test::PlannedForm& winograd() {
  static const test::PlannedForm form{plan_winograd3d, pack_winograd3d_weights, winograd3d_reference, record_winograd3d,
                                      false, 31};
  return form;
}

Result run_case(vk::Context& ctx, vk::KernelCache& kc, const Case& c) { return test::run_planned_case(ctx, kc, winograd(), c); }

class Winograd3dParity : public test::VkTest, public ::testing::WithParamInterface<Case> {};

TEST_P(Winograd3dParity, MatchesReference) {
  Result r = run_case(test::device(), test::kernels(), GetParam());
  // fp32 arithmetic over up to 64 products of 24 channels and the transforms' sums, against
  // the same algorithm in double.
  EXPECT_PARITY(r.got, r.want, 1e-10, 1e-4);
  EXPECT_TRUE(r.guards);
  // The algorithm is the convolution: with fp32 weights to rounding; with halves to their
  // rounding of the transformed weights (~2^-11 relative each).
  if (GetParam().fp16) {
    EXPECT_PARITY(r.want, r.direct, 1e-5, 2e-2);
  } else {
    EXPECT_PARITY(r.want, r.direct, 1e-12, 1e-5);
  }
}

INSTANTIATE_TEST_SUITE_P(
    Cases, Winograd3dParity,
    ::testing::Values(Case{shape(5, 6, 5, 7, 7)},                                        // odd sizes and channels
                      Case{shape(8, 1, 2, 3, 4), Activation::kNone},                     // thinner than a tile
                      Case{shape(8, 6, 6, 8, 8), Activation::kRelu, Residual::kBeforeActivation},
                      Case{shape(8, 6, 6, 8, 8), Activation::kRelu, Residual::kAfterActivation},
                      Case{shape(8, 6, 6, 8, 16), Activation::kRelu, Residual::kNone, true},  // fp16 weights
                      Case{shape(12, 5, 6, 4, 24), Activation::kRelu, Residual::kNone, false, {2, 4}},  // tiles
                      Case{shape(12, 5, 6, 4, 36), Activation::kRelu, Residual::kNone, true, {1, 8}},
                      Case{shape(12, 5, 6, 4, 40), Activation::kNone, Residual::kNone, false, {1, 8}},
                      Case{shape(20, 12, 10, 12, 12)}));                                 // several tile groups

class Winograd3dTiles : public test::VkTest {};

// Every GEMM tile built, at one shape with padded output blocks and a partial tile group.
TEST_F(Winograd3dTiles, EveryTileMatches) {
  test::expect_every_tile_matches(winograd(), winograd3d_tiles(), shape(12, 9, 10, 7, 36));
}

// A device that pretends bindings stop at 128 KiB: V goes to several chunks of input channels,
// M and the weights to several chunks of output blocks, and the result is the same.
TEST(Winograd3dSplit, TransformedVolumesBeyondOneBindingAreChunked) {
  test::SmallBindingDevice dev(131072);
  ASSERT_TRUE(dev.ok()) << dev.error;
  for (bool fp16 : {false, true}) {
    const Case c{shape(48, 4, 4, 6, 40), Activation::kRelu, Residual::kBeforeActivation, fp16, {2, 4}};
    Result r = run_case(*dev.ctx, *dev.kernels, c);
    EXPECT_GE(r.plan.c_chunks, 2u);
    EXPECT_GE(r.plan.chunks.size(), 2u);
    EXPECT_EQ(r.dispatches, r.plan.c_chunks + r.plan.chunks.size() + 1);
    EXPECT_PARITY(r.got, r.want, 1e-10, 1e-4);
    EXPECT_TRUE(r.guards);
  }
  EXPECT_EQ(dev.ctx->validation_errors(), 0u);
}

TEST(Winograd3dPlan, RefusesWhatItCannotCompute) {
  const auto [lim, f] = test::lavapipe_plan_device();
  const Conv3dShape s = shape(768, 40, 40, 16, 768);  // the official neck's first level
  auto p = plan_winograd3d(lim, f, s, false);
  ASSERT_TRUE(p.has_value()) << p.status().message();
  EXPECT_EQ(p->tiles, 20u * 20 * 8);
  uint64_t blocks = 0;
  for (size_t i = 0; i < p->chunks.size(); ++i) {
    EXPECT_LE(p->chunks.count[i] * uint64_t(64) * p->tile.mo * p->tpad * 16, lim.max_storage_buffer_range);
    blocks += p->chunks.count[i];
  }
  EXPECT_EQ(blocks, p->blocks);
  EXPECT_LE(uint64_t(64) * p->cc * p->tpad * 16, lim.max_storage_buffer_range);
  EXPECT_GE(p->cc * p->c_chunks, 192u);

  Conv3dShape strided = s;
  strided.stride = 2;
  EXPECT_FALSE(plan_winograd3d(lim, f, strided, false).has_value());
  Conv3dShape one = s;
  one.kernel = 1, one.pad = 0;
  EXPECT_FALSE(plan_winograd3d(lim, f, one, false).has_value());
  vk::DeviceFeatures no_shuffle = f;
  no_shuffle.subgroup_shuffle = false;
  EXPECT_FALSE(plan_winograd3d(lim, no_shuffle, s, false).has_value());
  vk::DeviceFeatures no_uint = f;
  no_uint.texel_rgba32ui = false;
  EXPECT_TRUE(plan_winograd3d(lim, no_uint, s, false).has_value());
  EXPECT_FALSE(plan_winograd3d(lim, no_uint, s, true).has_value());
  vk::DeviceLimits small = lim;
  small.max_texel_buffer_elements = 1u << 20;  // 16 MiB views: the transformed input does not fit
  EXPECT_FALSE(plan_winograd3d(small, f, s, false).has_value());
  EXPECT_FALSE(plan_winograd3d(lim, f, s, false, {3, 3}).has_value());  // no such GEMM tile
}

}  // namespace
}  // namespace ep::ops
