// Dense 3D convolution and the k2 s2 transposed convolution on the C4 volume layout against the
// scalar reference: batch norm folded, activations, both residual modes, tile variants, fp16
// weight storage, texel and storage-buffer reads, and weights split over several bindings (one
// tensor per chunk).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "embodied/ops/conv2d.h"
#include "embodied/ops/conv3d.h"
#include "embodied/ops/half.h"
#include "ops/volume_conv.h"
#include "support/parity.h"
#include "support/vk_fixture.h"

namespace ep::ops {
namespace {

struct Case {
  Conv3dShape s;
  Activation act = Activation::kNone;
  Residual residual = Residual::kNone;
  bool fp16 = false;
  Conv3dTile tile{};
  bool shared_weights = true;
  bool texel = true;  // the instantiations below run every case with both input reads
};

constexpr auto shape = test::volume_shape;

struct Result : test::VolumeRun {
  std::vector<float> want;
};

// Runs one case on `ctx` and its reference; weights are split as that device's bindings require.
Result run_case(vk::Context& ctx, vk::KernelCache& kc, const Case& c) {
  const Conv3dShape& s = c.s;
  const uint64_t cells_in = uint64_t(s.x) * s.y * s.z, cells_out = uint64_t(s.out_x()) * s.out_y() * s.out_z();
  const size_t per_out = size_t(s.cin) * s.taps();
  auto x = test::random_floats(cells_in * s.cin, 21);
  auto w = test::random_floats(s.cout * per_out, 22, -0.5f, 0.5f);
  auto gamma = test::random_floats(s.cout, 23, 0.5f, 1.5f), beta = test::random_floats(s.cout, 24);
  auto mean = test::random_floats(s.cout, 25), var = test::random_floats(s.cout, 26, 0.2f, 2.f);
  auto res = test::random_floats(cells_out * s.cout, 27);
  // Fold the BN (the transposed layout has its output channel on axis 1).
  std::vector<float> wf = w, bf(s.cout, 0.f);
  if (s.transposed) {
    for (uint32_t i = 0; i < s.cin; ++i)
      for (uint32_t o = 0; o < s.cout; ++o)
        for (uint32_t t = 0; t < 8; ++t) wf[(size_t(i) * s.cout + o) * 8 + t] *= gamma[o] / std::sqrt(var[o] + 1e-5f);
    for (uint32_t o = 0; o < s.cout; ++o) bf[o] = (0.f - mean[o]) * gamma[o] / std::sqrt(var[o] + 1e-5f) + beta[o];
  } else {
    fold_batch_norm(s.cout, uint32_t(per_out), wf.data(), bf.data(), gamma.data(), beta.data(), mean.data(), var.data(),
                    1e-5f);
  }
  if (c.fp16) {  // the reference sees the weights the device stores
    for (float& v : wf) v = half_to_float(float_to_half(v));
  }
  Result r;
  r.want.resize(cells_out * s.cout);
  Conv3dOptions opt;
  opt.act = c.act;
  opt.residual = c.residual;
  opt.fp16_weights = c.fp16;
  opt.tile = c.tile;
  opt.shared_weights = c.shared_weights;
  opt.texel = c.texel;
  conv3d_reference(s, opt, x.data(), wf.data(), bf.data(), res.data(), r.want.data());

  const Conv3dTile t = conv3d_tile(s, opt);
  std::vector<float> pw(uint64_t(conv3d_blocks(s, t)) * conv3d_block_floats(s, t)), pb(conv3d_packed_bias_floats(s, t));
  EXPECT_TRUE(pack_conv3d_weights(s, t, wf.data(), bf.data(), pw, pb).is_ok());
  auto chunks = conv3d_chunks(s, t, c.fp16, ctx.limits().max_storage_buffer_range);
  EXPECT_TRUE(chunks.has_value()) << chunks.status().message();
  if (!chunks) return r;
  auto record = [&](vk::GraphBuilder& g, vk::View gx, std::span<const vk::View> wv, vk::View gb, vk::View gr,
                    vk::View go) {
    // The reads the case asks for are the ones that run (the texel ones fit every case here).
    EXPECT_EQ(conv3d_texel_reads(ctx.limits(), ctx.features(), s, opt, gx.offset, wv),
              c.texel && ctx.features().texel_rgba32f && (!c.fp16 || ctx.features().texel_rgba32ui));
    return record_conv3d(g, s, opt, *chunks, gx, wv, gb, gr, go);
  };
  const auto weights = test::weight_chunks(pw, *chunks, conv3d_block_floats(s, t), c.fp16);
  static_cast<test::VolumeRun&>(r) = test::run_volume_op(ctx, kc, s, x, res, pb, weights, record);
  return r;
}

class Conv3dParity : public test::VkTest, public ::testing::WithParamInterface<Case> {};

TEST_P(Conv3dParity, MatchesReference) {
  Result r = run_case(test::device(), test::kernels(), GetParam());
  // fp32 accumulation over up to 27 * 24 terms in another order than the double reference.
  EXPECT_PARITY(r.got, r.want, 1e-10, 1e-4);
  EXPECT_TRUE(r.guards);
}

Case transposed(uint32_t cin, uint32_t x, uint32_t y, uint32_t z, uint32_t cout, Activation act, Residual res,
                bool fp16 = false, bool shared = true) {
  Case c;
  c.s = conv_transpose3d_shape(cin, x, y, z, cout);
  c.act = act, c.residual = res, c.fp16 = fp16, c.shared_weights = shared;
  return c;
}

std::vector<Case> cases(bool texel) {
  std::vector<Case> v = {
        Case{shape(5, 6, 5, 7, 7, 3, 1, 1), Activation::kRelu},                                  // odd sizes and channels
        Case{shape(8, 8, 6, 8, 12, 3, 2, 1), Activation::kRelu},                                 // stride 2
        Case{shape(8, 7, 5, 5, 8, 3, 2, 1), Activation::kNone},                                  // stride 2, odd sizes
        Case{shape(12, 8, 6, 8, 24, 1, 2, 0), Activation::kNone},                                // k1 s2 downsample
        Case{shape(16, 5, 4, 6, 81, 1, 1, 0), Activation::kNone},                                // 1x1 head
        Case{shape(8, 6, 6, 8, 8, 3, 1, 1), Activation::kRelu, Residual::kBeforeActivation},     // ResModule conv2
        Case{shape(8, 6, 6, 8, 8, 3, 1, 1), Activation::kRelu, Residual::kAfterActivation},      // top-down sum
        Case{shape(8, 6, 6, 8, 16, 3, 1, 1), Activation::kRelu, Residual::kNone, true},          // fp16 weights
        Case{shape(8, 4, 4, 4, 16, 3, 1, 1), Activation::kRelu, Residual::kNone, false, {2, 4}},  // tile variants
        Case{shape(8, 6, 6, 8, 16, 3, 1, 1), Activation::kRelu, Residual::kNone, false, {4, 4}},
        Case{shape(8, 6, 6, 8, 16, 3, 1, 1), Activation::kRelu, Residual::kNone, true, {1, 4}},
        Case{shape(8, 6, 6, 8, 8, 3, 1, 1), Activation::kRelu, Residual::kBeforeActivation, false, {}, false},  // plain
        Case{shape(8, 6, 6, 8, 8, 3, 1, 1), Activation::kRelu, Residual::kNone, true, {}, false},
        transposed(12, 3, 4, 3, 8, Activation::kRelu, Residual::kNone),                           // z tail
        transposed(8, 2, 2, 4, 6, Activation::kRelu, Residual::kAfterActivation, true),
        transposed(8, 2, 3, 4, 8, Activation::kNone, Residual::kBeforeActivation, false, false)};
  for (Case& c : v) c.texel = texel;
  return v;
}

INSTANTIATE_TEST_SUITE_P(Texel, Conv3dParity, ::testing::ValuesIn(cases(true)));
INSTANTIATE_TEST_SUITE_P(Storage, Conv3dParity, ::testing::ValuesIn(cases(false)));

// The texel reads are taken only where they fit; everything else reads storage buffers.
TEST(Conv3dTexelReads, FallBackWhereTheViewsDoNotFit) {
  vk::DeviceLimits lim;
  lim.max_texel_buffer_elements = 1u << 20;
  lim.min_texel_offset_alignment = 64;
  vk::DeviceFeatures f;
  f.texel_rgba32f = f.texel_rgba32ui = true;
  const Conv3dShape s = shape(16, 16, 16, 16, 16, 3, 1, 1);  // 4 x 4096 input texels
  Conv3dOptions opt;
  EXPECT_TRUE(conv3d_texel_reads(lim, f, s, opt, 256));
  Conv3dOptions off = opt;
  off.texel = false;
  EXPECT_FALSE(conv3d_texel_reads(lim, f, s, off, 256));
  vk::DeviceFeatures no_texels = f;
  no_texels.texel_rgba32f = false;
  EXPECT_FALSE(conv3d_texel_reads(lim, no_texels, s, opt, 256));
  vk::DeviceFeatures no_uint = f;
  no_uint.texel_rgba32ui = false;  // halves are read as uvec4 texels
  EXPECT_TRUE(conv3d_texel_reads(lim, no_uint, s, opt, 256));
  Conv3dOptions halves = opt;
  halves.fp16_weights = true;
  EXPECT_TRUE(conv3d_texel_reads(lim, f, s, halves, 256));
  EXPECT_FALSE(conv3d_texel_reads(lim, no_uint, s, halves, 256));
  EXPECT_FALSE(conv3d_texel_reads(lim, f, s, opt, 16));  // misaligned input
  const vk::View aligned[] = {vk::View(0, 0), vk::View(1, 128)}, misaligned[] = {vk::View(0, 0), vk::View(1, 32)};
  EXPECT_TRUE(conv3d_texel_reads(lim, f, s, opt, 0, aligned));
  EXPECT_FALSE(conv3d_texel_reads(lim, f, s, opt, 0, misaligned));  // a misaligned weight chunk
  EXPECT_TRUE(conv3d_texel_reads(lim, f, conv_transpose3d_shape(16, 4, 4, 4, 16), opt, 0));
  vk::DeviceLimits small = lim;
  small.max_texel_buffer_elements = 4 * 4096 - 1;  // the input does not fit
  EXPECT_FALSE(conv3d_texel_reads(small, f, s, opt, 0));
  small.max_texel_buffer_elements = 4 * 4096;
  EXPECT_TRUE(conv3d_texel_reads(small, f, s, opt, 0));
}

// A device that pretends bindings stop at 16 KiB: the weights go to several chunks, one
// dispatch each, and the result is the same.
TEST(Conv3dSplit, WeightsBeyondOneBindingAreChunked) {
  test::SmallBindingDevice dev(16384);
  ASSERT_TRUE(dev.ok()) << dev.error;
  for (const Case& c : {Case{shape(12, 4, 4, 4, 40, 3, 1, 1), Activation::kRelu}, // 5 blocks of 10.4 KB
                        Case{shape(12, 4, 4, 4, 40, 3, 1, 1), Activation::kRelu, Residual::kNone, true},
                        transposed(24, 2, 2, 2, 32, Activation::kRelu, Residual::kNone)}) {
    Result r = run_case(*dev.ctx, *dev.kernels, c);
    EXPECT_GE(r.dispatches, 2u);
    EXPECT_PARITY(r.got, r.want, 1e-10, 1e-4);
    EXPECT_TRUE(r.guards);
  }
  EXPECT_EQ(dev.ctx->validation_errors(), 0u);
}

TEST(Conv3dShapes, ChunksAndRefusals) {
  Conv3dShape s = shape(3072, 10, 10, 4, 3072, 3, 1, 1);  // the full neck's largest kernel
  const Conv3dTile t = conv3d_tile(s, {});
  auto c = conv3d_chunks(s, t, false, 128ull << 20);
  ASSERT_TRUE(c.has_value());
  uint64_t total = 0;
  for (size_t i = 0; i < c->size(); ++i) {
    EXPECT_LE(c->bytes(i), 128ull << 20);
    total += c->count[i];
  }
  EXPECT_EQ(total, conv3d_blocks(s, t));
  EXPECT_EQ(c->size(), 8u);  // 1.02 GB in 8 chunks of <= 128 MiB
  auto h = conv3d_chunks(s, t, true, 128ull << 20);
  ASSERT_TRUE(h.has_value());
  EXPECT_EQ(h->size(), 4u);
  EXPECT_FALSE(conv3d_chunks(s, t, false, 1024).has_value());  // one block exceeds the binding
  EXPECT_DOUBLE_EQ(s.macs(), 3072.0 * 3072 * 27 * 400);
}

}  // namespace
}  // namespace ep::ops
