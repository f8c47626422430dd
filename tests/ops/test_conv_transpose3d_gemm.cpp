// The k2 s2 transposed convolution as a GEMM (ops/conv3d_gemm: 8 parity points over the input
// volume itself, scattered to the output parities) against its scalar reference (the algorithm
// from the packed weights, in double) and that reference against the direct transposed
// convolution's: odd sizes and channels, every GEMM tile, fp16 weight storage, both residual
// modes, the weights split over several bindings, and the plans it refuses.
#include <gtest/gtest.h>

#include <vector>

#include "embodied/ops/conv3d_gemm.h"
#include "ops/volume_conv.h"
#include "support/parity.h"
#include "support/vk_fixture.h"

namespace ep::ops {
namespace {

using Case = test::PlannedCase;
using Result = test::PlannedRun;

const test::PlannedForm& gemm() {
  static const test::PlannedForm form{plan_conv3d_gemm, pack_conv3d_gemm_weights, conv3d_gemm_reference, record_conv3d_gemm,
                                      true, 53};
  return form;
}

Conv3dShape up(uint32_t cin, uint32_t x, uint32_t y, uint32_t z, uint32_t cout) {
  return conv_transpose3d_shape(cin, x, y, z, cout);
}

Result run_case(vk::Context& ctx, vk::KernelCache& kc, const Case& c) { return test::run_planned_case(ctx, kc, gemm(), c); }

class ConvTranspose3dGemmParity : public test::VkTest, public ::testing::WithParamInterface<Case> {};

TEST_P(ConvTranspose3dGemmParity, MatchesReference) {
  Result r = run_case(test::device(), test::kernels(), GetParam());
  EXPECT_EQ(r.plan.points, 8u);
  EXPECT_TRUE(r.plan.shared_v);
  EXPECT_EQ(r.dispatches, r.plan.chunks.size());  // no gather
  // fp32 accumulation over up to 20 products in another order than the double reference.
  EXPECT_PARITY(r.got, r.want, 1e-10, 1e-4);
  EXPECT_TRUE(r.guards);
  // The packed weights are the kernel rearranged: the algorithm is the transposed convolution exactly.
  EXPECT_PARITY(r.want, r.direct, 1e-12, 1e-6);
}

INSTANTIATE_TEST_SUITE_P(
    Cases, ConvTranspose3dGemmParity,
    ::testing::Values(Case{up(5, 3, 5, 7, 7)},                                         // odd sizes and channels
                      Case{up(8, 1, 1, 2, 4), Activation::kNone},                      // a single input row
                      Case{up(8, 4, 3, 4, 8), Activation::kRelu, Residual::kBeforeActivation},
                      Case{up(8, 4, 3, 4, 8), Activation::kRelu, Residual::kAfterActivation},
                      Case{up(8, 3, 3, 4, 16), Activation::kRelu, Residual::kNone, true},  // fp16 weights
                      Case{up(20, 12, 10, 6, 12)}));                                   // several tile groups

class ConvTranspose3dGemmTiles : public test::VkTest {};

// Every GEMM tile built, at one shape with padded output blocks and a partial tile group.
TEST_F(ConvTranspose3dGemmTiles, EveryTileMatches) {
  test::expect_every_tile_matches(gemm(), conv3d_gemm_tiles(), up(12, 5, 6, 7, 36));
}

// A device that pretends bindings stop at 128 KiB: the weights go to several chunks of output
// blocks, one GEMM dispatch each, and the result is the same.
TEST(ConvTranspose3dGemmSplit, WeightsBeyondOneBindingAreChunked) {
  test::SmallBindingDevice dev(131072);
  ASSERT_TRUE(dev.ok()) << dev.error;
  for (bool fp16 : {false, true}) {
    // 5 output blocks of 64 KiB (fp16: 32 KiB) of weights each; the output 120 KiB.
    const Case c{up(128, 4, 4, 3, 80), Activation::kRelu, Residual::kAfterActivation, fp16, {2, 4}};
    Result r = run_case(*dev.ctx, *dev.kernels, c);
    EXPECT_GE(r.plan.chunks.size(), 2u);
    EXPECT_EQ(r.dispatches, r.plan.chunks.size());
    EXPECT_PARITY(r.got, r.want, 1e-10, 1e-4);
    EXPECT_TRUE(r.guards);
  }
  EXPECT_EQ(dev.ctx->validation_errors(), 0u);
}

TEST(ConvTranspose3dGemmPlan, RefusesWhatItCannotCompute) {
  const auto [lim, f] = test::lavapipe_plan_device();
  const Conv3dShape s = up(1536, 20, 20, 8, 768);  // the official neck's up block 1
  for (bool fp16 : {false, true}) {
    auto p = plan_conv3d_gemm(lim, f, s, fp16);
    ASSERT_TRUE(p.has_value()) << p.status().message();
    EXPECT_EQ(p->points, 8u);
    EXPECT_EQ(p->tiles, 20u * 20 * 8);  // one per input cell
    EXPECT_EQ(p->k4, 384u);
    uint64_t blocks = 0;
    for (size_t i = 0; i < p->chunks.size(); ++i) {
      EXPECT_LE(p->chunks.bytes(i), lim.max_storage_buffer_range);
      blocks += p->chunks.count[i];
    }
    EXPECT_EQ(blocks, p->blocks);
    EXPECT_EQ(p->blocks * p->tile.mo * 4, 768u);
  }

  Conv3dShape k3 = s;
  k3.kernel = 3;
  EXPECT_FALSE(plan_conv3d_gemm(lim, f, k3, false).has_value());
  Conv3dShape padded = s;
  padded.pad = 1;
  EXPECT_FALSE(plan_conv3d_gemm(lim, f, padded, false).has_value());
  Conv3dShape stride1 = s;
  stride1.stride = 1;
  EXPECT_FALSE(plan_conv3d_gemm(lim, f, stride1, false).has_value());
  vk::DeviceFeatures no_shuffle = f;
  no_shuffle.subgroup_shuffle = false;
  EXPECT_FALSE(plan_conv3d_gemm(lim, no_shuffle, s, false).has_value());
  vk::DeviceFeatures no_halves = f;
  no_halves.texel_rgba32ui = false;
  EXPECT_FALSE(plan_conv3d_gemm(lim, no_halves, s, true).has_value());
  EXPECT_TRUE(plan_conv3d_gemm(lim, no_halves, s, false).has_value());
  EXPECT_FALSE(plan_conv3d_gemm(lim, f, s, false, {3, 3}).has_value());  // no such GEMM tile
  // The output (768 channels at 40 x 40 x 16, 79 MB) beyond a 64 MiB binding.
  vk::DeviceLimits small = lim;
  small.max_storage_buffer_range = 64u << 20;
  EXPECT_FALSE(plan_conv3d_gemm(small, f, s, false).has_value());
}

}  // namespace
}  // namespace ep::ops
