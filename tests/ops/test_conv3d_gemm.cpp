// The strided 3x3x3 and 1x1x1 convolutions' implicit GEMM against its scalar reference (the algorithm from
// the packed weights, in double) and that reference against the direct convolution's: odd sizes
// and channels, every GEMM tile, fp16 weight storage, both residual modes, and the gathered input
// and the weights split over several bindings.
#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

#include "embodied/ops/conv3d_gemm.h"
#include "embodied/ops/half.h"
#include "ops/volume_conv.h"
#include "support/parity.h"
#include "support/vk_fixture.h"

namespace ep::ops {
namespace {

Conv3dShape shape(uint32_t cin, uint32_t x, uint32_t y, uint32_t z, uint32_t cout, uint32_t kernel = 3) {
  return test::volume_shape(cin, x, y, z, cout, kernel, 2, kernel / 2);
}

using Case = test::PlannedCase;
using Result = test::PlannedRun;

const test::PlannedForm& gemm() {
  static const test::PlannedForm form{plan_conv3d_gemm, pack_conv3d_gemm_weights, conv3d_gemm_reference, record_conv3d_gemm,
                                      true, 41};
  return form;
}

Result run_case(vk::Context& ctx, vk::KernelCache& kc, const Case& c) { return test::run_planned_case(ctx, kc, gemm(), c); }

class Conv3dGemmParity : public test::VkTest, public ::testing::WithParamInterface<Case> {};

TEST_P(Conv3dGemmParity, MatchesReference) {
  Result r = run_case(test::device(), test::kernels(), GetParam());
  // fp32 accumulation over up to 27 x 24 products in another order than the double reference.
  EXPECT_PARITY(r.got, r.want, 1e-10, 1e-4);
  EXPECT_TRUE(r.guards);
  // The packed weights are the kernel rearranged: the algorithm is the convolution exactly.
  EXPECT_PARITY(r.want, r.direct, 1e-12, 1e-6);
}

INSTANTIATE_TEST_SUITE_P(
    Cases, Conv3dGemmParity,
    ::testing::Values(Case{shape(5, 7, 6, 5, 7)},                                        // odd sizes and channels
                      Case{shape(8, 1, 2, 3, 4), Activation::kNone},                     // thinner than the kernel
                      Case{shape(8, 8, 6, 8, 8), Activation::kRelu, Residual::kBeforeActivation},
                      Case{shape(8, 8, 6, 8, 8), Activation::kRelu, Residual::kAfterActivation},
                      Case{shape(8, 6, 6, 8, 16), Activation::kRelu, Residual::kNone, true},  // fp16 weights
                      Case{shape(20, 24, 20, 24, 12)},                                  // several tile groups
                      Case{shape(12, 9, 8, 7, 20, 1), Activation::kNone},               // the 1x1x1 shortcut
                      Case{shape(12, 9, 8, 7, 20, 1), Activation::kRelu, Residual::kAfterActivation, true}));

class Conv3dGemmTiles : public test::VkTest {};

// Every GEMM tile built, at one shape with padded output blocks and a partial tile group.
TEST_F(Conv3dGemmTiles, EveryTileMatches) {
  test::expect_every_tile_matches(gemm(), conv3d_gemm_tiles(), shape(12, 9, 10, 7, 36));
}

// A device that pretends bindings stop at 128 KiB: the gathered input goes to several chunks of
// taps x input vec4s, the weights to several chunks of output blocks, and the result is the same.
TEST(Conv3dGemmSplit, GatheredInputAndWeightsBeyondOneBindingAreChunked) {
  test::SmallBindingDevice dev(131072);
  ASSERT_TRUE(dev.ok()) << dev.error;
  for (bool fp16 : {false, true}) {
    const Case c{shape(32, 10, 8, 12, 72), Activation::kRelu, Residual::kBeforeActivation, fp16, {2, 4}};
    Result r = run_case(*dev.ctx, *dev.kernels, c);
    EXPECT_GE(r.plan.c_chunks, 2u);
    EXPECT_GE(r.plan.chunks.size(), 2u);
    EXPECT_EQ(r.dispatches, r.plan.c_chunks + r.plan.chunks.size());
    EXPECT_PARITY(r.got, r.want, 1e-10, 1e-4);
    EXPECT_TRUE(r.guards);
  }
  EXPECT_EQ(dev.ctx->validation_errors(), 0u);
}

TEST(Conv3dGemmPlan, RefusesWhatItCannotCompute) {
  const auto [lim, f] = test::lavapipe_plan_device();
  const Conv3dShape s = shape(1536, 20, 20, 8, 3072);  // the official neck's level 2 downsampling
  auto p = plan_conv3d_gemm(lim, f, s, false);
  ASSERT_TRUE(p.has_value()) << p.status().message();
  EXPECT_EQ(p->tiles, 10u * 10 * 4);
  EXPECT_EQ(p->k4, 27u * 384);
  uint64_t blocks = 0;
  for (size_t i = 0; i < p->chunks.size(); ++i) {
    EXPECT_LE(p->chunks.bytes(i), lim.max_texel_buffer_elements * 16);
    blocks += p->chunks.count[i];
  }
  EXPECT_EQ(blocks, p->blocks);
  EXPECT_LE(uint64_t(p->cc) * p->tpad * 16, lim.max_storage_buffer_range);
  EXPECT_GE(p->cc * p->c_chunks, p->k4);

  Conv3dShape one = s;
  one.stride = 1;
  EXPECT_FALSE(plan_conv3d_gemm(lim, f, one, false).has_value());
  Conv3dShape k1 = s;
  k1.kernel = 1, k1.pad = 0;
  EXPECT_TRUE(plan_conv3d_gemm(lim, f, k1, false).has_value());
  k1.pad = 1;
  EXPECT_FALSE(plan_conv3d_gemm(lim, f, k1, false).has_value());
  Conv3dShape k5 = s;
  k5.kernel = 5, k5.pad = 2;
  EXPECT_FALSE(plan_conv3d_gemm(lim, f, k5, false).has_value());
  vk::DeviceFeatures no_shuffle = f;
  no_shuffle.subgroup_shuffle = false;
  EXPECT_FALSE(plan_conv3d_gemm(lim, no_shuffle, s, false).has_value());
  EXPECT_FALSE(plan_conv3d_gemm(lim, f, s, false, {3, 3}).has_value());  // no such GEMM tile
}

}  // namespace
}  // namespace ep::ops
