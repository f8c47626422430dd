#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ostream>
#include <vector>

#include "embodied/ops/conv2d.h"
#include "support/parity.h"
#include "support/vk_fixture.h"

namespace ep::ops {
namespace {

using test::GuardedBuffer;

struct Case {
  Conv2dShape s;
  Activation act;
  bool residual;
  Conv2dTile tile;
  bool shared_weights = true;
  bool texel = true;  // the instantiations below run every case on both read paths
  Conv2dAlgorithm algorithm = Conv2dAlgorithm::kDirect;
};

const char* algorithm_name(Conv2dAlgorithm a) {
  switch (a) {
    case Conv2dAlgorithm::kWinograd2: return " winograd2";
    case Conv2dAlgorithm::kWinograd4: return " winograd4";
    case Conv2dAlgorithm::kGatherGemm: return " gather";
    case Conv2dAlgorithm::kAuto: return " auto";
    default: return "";
  }
}

// Readable (and stable) test names in CTest.
void PrintTo(const Case& c, std::ostream* os) {
  *os << c.s.batch << "x" << c.s.cin << "x" << c.s.height << "x" << c.s.width << "->" << c.s.cout << " k"
      << c.s.kernel_h << "x" << c.s.kernel_w << " s" << c.s.stride << " tile" << c.tile.px << "x" << c.tile.ocv
      << (c.residual ? " residual" : "") << (c.shared_weights ? "" : " plain") << (c.texel ? " texel" : " storage")
      << algorithm_name(c.algorithm);
}

Conv2dShape shape(uint32_t n, uint32_t cin, uint32_t h, uint32_t w, uint32_t cout, uint32_t k, uint32_t stride, uint32_t pad) {
  Conv2dShape s;
  s.batch = n; s.cin = cin; s.height = h; s.width = w; s.cout = cout;
  s.kernel_h = s.kernel_w = k; s.stride = stride; s.pad_h = s.pad_w = pad;
  return s;
}

Conv2dShape rect(uint32_t cin, uint32_t h, uint32_t w, uint32_t cout, uint32_t kh, uint32_t kw, uint32_t ph, uint32_t pw) {
  Conv2dShape s = shape(1, cin, h, w, cout, 1, 1, 0);
  s.kernel_h = kh; s.kernel_w = kw; s.pad_h = ph; s.pad_w = pw;
  return s;
}

class Conv2dParity : public test::VkTest, public ::testing::WithParamInterface<Case> {};

TEST_P(Conv2dParity, MatchesUnfoldedReference) {
  const Case c = GetParam();
  const Conv2dShape& s = c.s;
  const uint32_t ho = s.out_height(), wo = s.out_width();
  const size_t n_in = size_t(s.batch) * s.cin * s.height * s.width;
  const size_t n_out = size_t(s.batch) * s.cout * ho * wo;
  const size_t per_out = size_t(s.cin) * s.kernel_h * s.kernel_w;
  auto x = test::random_floats(n_in, 11);
  auto w = test::random_floats(s.cout * per_out, 12, -0.5f, 0.5f);
  auto gamma = test::random_floats(s.cout, 13, 0.5f, 1.5f), beta = test::random_floats(s.cout, 14);
  auto mean = test::random_floats(s.cout, 15), var = test::random_floats(s.cout, 16, 0.2f, 2.f);
  auto res = test::random_floats(n_out, 17);
  const float eps = 1e-5f;

  // Reference: conv without bias, then batch norm, residual and activation, in NCHW.
  std::vector<float> want(n_out);
  Conv2dOptions plain;
  conv2d_reference(s, plain, x.data(), w.data(), nullptr, nullptr, want.data());
  for (uint32_t b = 0; b < s.batch; ++b)
    for (uint32_t o = 0; o < s.cout; ++o)
      for (uint32_t p = 0; p < ho * wo; ++p) {
        float& v = want[(size_t(b) * s.cout + o) * ho * wo + p];
        v = (v - mean[o]) / std::sqrt(var[o] + eps) * gamma[o] + beta[o];
        if (c.residual) v += res[(size_t(b) * s.cout + o) * ho * wo + p];
        v = activate(v, c.act);
      }

  // Device: BN folded into weights and bias, C4 layout.
  Conv2dOptions opt{c.act, c.residual, c.tile, c.shared_weights, c.texel, c.algorithm};
  std::vector<float> wf = w, bf(s.cout, 0.f);
  fold_batch_norm(s.cout, per_out, wf.data(), bf.data(), gamma.data(), beta.data(), mean.data(), var.data(), eps);
  std::vector<float> pw(conv2d_packed_weight_floats(s, opt)), pb(conv2d_packed_bias_floats(s, opt));
  ASSERT_TRUE(pack_conv2d_weights(s, opt, wf.data(), bf.data(), pw, pb).is_ok());
  std::vector<float> x4(conv2d_input_bytes(s) / 4), r4(conv2d_output_bytes(s) / 4);
  nchw_to_c4(s.batch, s.cin, s.height, s.width, x.data(), x4.data());
  nchw_to_c4(s.batch, s.cout, ho, wo, res.data(), r4.data());

  vk::GraphBuilder g(test::device(), test::kernels());
  GuardedBuffer gx(g, "x", x4.size(), x4.data()), gw(g, "w", pw.size(), pw.data()), gb(g, "b", pb.size(), pb.data());
  GuardedBuffer gr(g, "res", r4.size(), r4.data()), go(g, "out", r4.size());
  // The path the case asks for is the one that runs (the texel one fits every case here).
  if (conv2d_algorithm(s, opt) == Conv2dAlgorithm::kDirect) {
    ASSERT_EQ(conv2d_texel_path(test::device().limits(), test::device().features(), s, opt, gx.view().offset,
                                gw.view().offset),
              c.texel && test::device().features().texel_rgba32f);
  }
  ASSERT_TRUE(record_conv2d(g, s, opt, gx.view(), gw.view(), gb.view(), gr.view(), go.view()).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());
  std::vector<float> got4 = go.read(**graph), got(n_out);
  c4_to_nchw(s.batch, s.cout, ho, wo, got4.data(), got.data());
  // Padding channels of the C4 output must be exactly zero (bias and weights are zero there).
  for (uint32_t b = 0; b < s.batch; ++b)
    for (uint32_t o = s.cout; o < c4(s.cout) * 4; ++o)
      for (uint32_t p = 0; p < ho * wo; ++p) {
        const float v = got4[((size_t(b) * c4(s.cout) + o / 4) * ho * wo + p) * 4 + o % 4];
        ASSERT_EQ(v, c.act == Activation::kSigmoid ? 0.5f : 0.f);
      }
  // Tolerance: fp32 accumulation over up to ~600 terms in a different order than the double
  // reference, and the fold's rounding: 1e-10 NMSE, 1e-4 absolute on O(1..10) outputs. Winograd
  // F(4x4) adds the rounding of its transforms (entries up to 8 in A^T, 5 in B^T): 1e-9 and
  // 5e-4; F(2x2) stays at the direct kernel's bounds.
  const bool f4 = conv2d_algorithm(s, opt) == Conv2dAlgorithm::kWinograd4;
  EXPECT_PARITY(got, want, f4 ? 1e-9 : 1e-10, f4 ? 5e-4 : 1e-4);
  EXPECT_TRUE(go.guards_intact(**graph));
}

std::vector<Case> cases(bool texel) {
  std::vector<Case> v = {
  Case{shape(1, 3, 17, 19, 16, 7, 2, 3), Activation::kRelu, false, {}},    // stem-like, odd size
          Case{shape(2, 16, 9, 11, 12, 1, 1, 0), Activation::kNone, false, {}},    // 1x1, batch 2
          Case{shape(1, 8, 13, 10, 8, 3, 1, 1), Activation::kRelu, true, {}},      // 3x3 + residual
          Case{shape(1, 8, 13, 10, 20, 3, 2, 1), Activation::kRelu, false, {}},    // 3x3 stride 2
          Case{shape(1, 12, 7, 7, 24, 1, 2, 0), Activation::kNone, false, {}},     // strided 1x1 downsample
          Case{shape(1, 5, 6, 9, 7, 3, 1, 1), Activation::kElu, false, {}},        // channels not a multiple of 4
          Case{shape(1, 4, 5, 3, 2, 3, 1, 0), Activation::kNone, true, {}},        // tiny output, no pad
          Case{shape(1, 16, 9, 9, 32, 3, 1, 1), Activation::kRelu, true, {2, 4}},  // forced variants
          Case{shape(1, 16, 9, 9, 32, 3, 1, 1), Activation::kRelu, false, {1, 4}},
          Case{shape(1, 16, 9, 23, 16, 3, 2, 1), Activation::kRelu, false, {8, 1}},
          Case{shape(1, 16, 9, 9, 12, 1, 1, 0), Activation::kSigmoid, false, {4, 1}},
          Case{rect(8, 7, 12, 8, 3, 1, 1, 0), Activation::kNone, false, {}},       // non-square kernel and padding
          Case{rect(8, 7, 12, 8, 1, 5, 0, 2), Activation::kNone, false, {4, 1}},
          Case{shape(1, 8, 13, 10, 8, 3, 1, 1), Activation::kRelu, true, {}, false},  // without subgroup shuffles
          Case{shape(1, 12, 7, 7, 24, 1, 2, 0), Activation::kNone, false, {2, 4}, false}
  };
  for (Case& c : v) c.texel = texel;
  return v;
}

// Winograd at both tile sizes: odd sizes (partial tiles), batch, padding 0 and 1, residual,
// channels not a multiple of 4, outputs split over weight blocks, a 1-row GEMM (3 x 3 output).
std::vector<Case> winograd_cases(bool texel) {
  std::vector<Case> v;
  for (Conv2dAlgorithm a : {Conv2dAlgorithm::kWinograd2, Conv2dAlgorithm::kWinograd4}) {
    for (Case c : {Case{shape(1, 8, 13, 10, 8, 3, 1, 1), Activation::kRelu, true, {}},
                   Case{shape(2, 16, 9, 11, 40, 3, 1, 1), Activation::kNone, false, {}},
                   Case{shape(1, 5, 6, 9, 7, 3, 1, 0), Activation::kElu, false, {}},
                   Case{shape(1, 12, 3, 3, 16, 3, 1, 1), Activation::kRelu, true, {}},
                   Case{shape(1, 16, 17, 15, 12, 3, 1, 1), Activation::kSigmoid, false, {2, 2}, false}}) {
      c.algorithm = a;
      c.texel = texel;
      v.push_back(c);
    }
  }
  // The automatic choice takes Winograd F(4x4) for 3x3 at stride 1 from 64 channels on.
  v.push_back(Case{shape(1, 64, 7, 9, 64, 3, 1, 1), Activation::kRelu, true, {}, true, texel, Conv2dAlgorithm::kAuto});
  return v;
}

// The gathered GEMM (forced): stride 2 pad 1 at odd sizes (the zeros of the padding on every
// side), batch, residual, channels not a multiple of 4, outputs over several weight blocks, the
// 7x7 stride-2 stem, a non-square kernel, stride 1, and forced GEMM tiles.
std::vector<Case> gather_cases(bool texel) {
  std::vector<Case> v = {
      Case{shape(1, 8, 13, 11, 20, 3, 2, 1), Activation::kRelu, false, {}},
      Case{shape(2, 16, 9, 7, 40, 3, 2, 1), Activation::kNone, true, {}},
      Case{shape(1, 5, 7, 9, 7, 3, 2, 1), Activation::kElu, false, {}},
      Case{shape(1, 3, 17, 19, 16, 7, 2, 3), Activation::kRelu, false, {}},
      Case{rect(8, 7, 12, 8, 3, 1, 1, 0), Activation::kNone, true, {}},
      Case{shape(1, 12, 9, 9, 16, 3, 1, 1), Activation::kSigmoid, false, {}},
      Case{shape(1, 16, 9, 23, 16, 3, 2, 1), Activation::kRelu, true, {4, 1}},
      Case{shape(1, 16, 11, 11, 32, 3, 2, 1), Activation::kRelu, false, {2, 4}, false},
  };
  for (Case& c : v) {
    c.algorithm = Conv2dAlgorithm::kGatherGemm;
    c.texel = texel;
  }
  // The automatic choice takes it for 3x3 at stride 2 from 128 channels on.
  v.push_back(Case{shape(1, 128, 9, 7, 128, 3, 2, 1), Activation::kRelu, true, {}, true, texel, Conv2dAlgorithm::kAuto});
  return v;
}

INSTANTIATE_TEST_SUITE_P(Texel, Conv2dParity, ::testing::ValuesIn(cases(true)));
INSTANTIATE_TEST_SUITE_P(Storage, Conv2dParity, ::testing::ValuesIn(cases(false)));
INSTANTIATE_TEST_SUITE_P(WinogradTexel, Conv2dParity, ::testing::ValuesIn(winograd_cases(true)));
INSTANTIATE_TEST_SUITE_P(WinogradStorage, Conv2dParity, ::testing::ValuesIn(winograd_cases(false)));
INSTANTIATE_TEST_SUITE_P(GatherTexel, Conv2dParity, ::testing::ValuesIn(gather_cases(true)));
INSTANTIATE_TEST_SUITE_P(GatherStorage, Conv2dParity, ::testing::ValuesIn(gather_cases(false)));

TEST(Conv2dAlgorithm, WinogradOnlyFor3x3Stride1GatherFor3x3Stride2) {
  Conv2dOptions opt;
  EXPECT_EQ(conv2d_algorithm(shape(1, 64, 30, 30, 64, 3, 1, 1), opt), Conv2dAlgorithm::kWinograd4);
  EXPECT_EQ(conv2d_algorithm(shape(1, 64, 30, 30, 64, 3, 2, 1), opt), Conv2dAlgorithm::kDirect);
  EXPECT_EQ(conv2d_algorithm(shape(1, 128, 30, 30, 128, 3, 2, 1), opt), Conv2dAlgorithm::kGatherGemm);
  EXPECT_EQ(conv2d_algorithm(shape(1, 128, 30, 30, 128, 1, 2, 0), opt), Conv2dAlgorithm::kDirect);
  EXPECT_EQ(conv2d_algorithm(shape(1, 128, 30, 30, 128, 3, 1, 1), opt), Conv2dAlgorithm::kWinograd4);
  EXPECT_EQ(conv2d_algorithm(shape(1, 64, 30, 30, 64, 1, 1, 0), opt), Conv2dAlgorithm::kDirect);
  EXPECT_EQ(conv2d_algorithm(shape(1, 3, 30, 30, 64, 7, 2, 3), opt), Conv2dAlgorithm::kDirect);
  EXPECT_EQ(conv2d_algorithm(shape(1, 32, 30, 30, 64, 3, 1, 1), opt), Conv2dAlgorithm::kDirect);  // narrow
  EXPECT_EQ(conv2d_algorithm(shape(1, 64, 30, 30, 32, 3, 1, 1), opt), Conv2dAlgorithm::kDirect);
  opt.algorithm = Conv2dAlgorithm::kDirect;
  EXPECT_EQ(conv2d_algorithm(shape(1, 64, 30, 30, 64, 3, 1, 1), opt), Conv2dAlgorithm::kDirect);
  EXPECT_EQ(conv2d_algorithm(shape(1, 128, 30, 30, 128, 3, 2, 1), opt), Conv2dAlgorithm::kDirect);
  // A forced Winograd on a shape it cannot run is refused when packing.
  opt.algorithm = Conv2dAlgorithm::kWinograd4;
  const Conv2dShape s = shape(1, 4, 8, 8, 4, 3, 2, 1);
  std::vector<float> w(4 * 4 * 9, 0.f), pw(conv2d_packed_weight_floats(s, opt)), pb(conv2d_packed_bias_floats(s, opt));
  EXPECT_FALSE(pack_conv2d_weights(s, opt, w.data(), nullptr, pw, pb).is_ok());
}

// The texel path is taken only where it fits; everything else falls back to storage buffers.
TEST(Conv2dTexelPath, FallsBackWhereTexelViewsDoNotFit) {
  vk::DeviceLimits lim;
  lim.max_texel_buffer_elements = 1u << 20;
  lim.min_texel_offset_alignment = 64;
  vk::DeviceFeatures f;
  f.texel_rgba32f = true;
  const Conv2dShape s = shape(1, 64, 32, 32, 64, 3, 1, 1);  // 16 x 32 x 32 input texels
  Conv2dOptions opt;
  EXPECT_TRUE(conv2d_texel_path(lim, f, s, opt, 256, 512));
  Conv2dOptions off = opt;
  off.texel = false;
  EXPECT_FALSE(conv2d_texel_path(lim, f, s, off, 256, 512));
  vk::DeviceFeatures no_texels = f;
  no_texels.texel_rgba32f = false;
  EXPECT_FALSE(conv2d_texel_path(lim, no_texels, s, opt, 256, 512));
  EXPECT_FALSE(conv2d_texel_path(lim, f, s, opt, 16, 512));   // misaligned input
  EXPECT_FALSE(conv2d_texel_path(lim, f, s, opt, 256, 48));   // misaligned weights
  vk::DeviceLimits small = lim;
  small.max_texel_buffer_elements = 16 * 32 * 32 - 1;         // the input does not fit
  EXPECT_FALSE(conv2d_texel_path(small, f, s, opt, 0, 0));
  // Weights split over dispatches: fine while one block fits and blocks stay aligned.
  const Conv2dTile t = conv2d_tile(s, opt);
  const uint64_t block_texels = uint64_t(c4(s.cin)) * 9 * t.ocv * 4;
  small.max_texel_buffer_elements = std::max<uint64_t>(block_texels, 16 * 32 * 32);
  EXPECT_TRUE(conv2d_texel_path(small, f, s, opt, 0, 0));
  small.max_texel_buffer_elements = block_texels - 1;         // one block does not fit
  EXPECT_FALSE(conv2d_texel_path(small, f, shape(1, 64, 8, 8, 64, 3, 1, 1), opt, 0, 0));
}

class Conv2dTexelViews : public test::VkTest {};

// The graph checks texel bindings against the shader's reflection: read-only, aligned, whole texels.
TEST_F(Conv2dTexelViews, GraphRefusesBadTexelBindings) {
  if (!test::device().features().texel_rgba32f) GTEST_SKIP() << "no RGBA32F texel buffers";
  const Conv2dShape s = shape(1, 4, 8, 8, 4, 1, 1, 0);
  const Conv2dOptions opt;
  const Conv2dTile t = conv2d_tile(s, opt);
  char name[48];
  std::snprintf(name, sizeof(name), "conv2d_px%u_oc%u_texel_plain", t.px, t.ocv);
  struct Push { uint32_t v[11]; } push{};
  push.v[10] = 1;
  const uint64_t in = conv2d_input_bytes(s), w = conv2d_packed_weight_floats(s, opt) * 4;
  const uint64_t b = conv2d_packed_bias_floats(s, opt) * 4, o = conv2d_output_bytes(s);
  auto run = [&](vk::Arg x, vk::Arg wt) {
    vk::GraphBuilder g(test::device(), test::kernels());
    const auto st = vk::MemoryCategory::kState;
    const vk::TensorId tx = g.tensor("x", in + 256, st), tw = g.tensor("w", w + 256, st), tb = g.tensor("b", b, st),
                       ty = g.tensor("y", o, st);
    x.tensor = tx;
    wt.tensor = tw;
    const vk::Arg args[] = {x, wt, vk::in(tb, b), vk::in(tb, b), vk::out(ty, o)};
    return g.dispatch(name, {1, 1, 1, 0, 0, 1, 64}, args, &push, sizeof(push), {1, 1, 1});
  };
  EXPECT_TRUE(run(vk::in(vk::View(0, 0), in), vk::in(vk::View(0, 0), w)).is_ok());
  EXPECT_FALSE(run(vk::inout(vk::View(0, 0), in), vk::in(vk::View(0, 0), w)).is_ok());   // written
  EXPECT_FALSE(run(vk::in(vk::View(0, 4), in), vk::in(vk::View(0, 0), w)).is_ok());      // misaligned
  EXPECT_FALSE(run(vk::in(vk::View(0, 0), in), vk::in(vk::View(0, 0), w - 4)).is_ok());  // part of a texel
}

}  // namespace
}  // namespace ep::ops
