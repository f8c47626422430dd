#include <gtest/gtest.h>

#include <cstring>
#include <string>

#include "embodied/ops/half.h"
#include "embodied/ops/matmul.h"
#include "support/parity.h"
#include "support/vk_fixture.h"

namespace ep::ops {
namespace {

using test::GuardedBuffer;

struct Case {
  const char* name;
  MatmulParams p;
  bool in_place_residual = false;  // out is the residual buffer
};
void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

MatmulParams mm(uint32_t m, uint32_t k, uint32_t n, WeightLayout layout = WeightLayout::kNK) {
  MatmulParams p;
  p.m = m, p.k = k, p.n = n, p.w_layout = layout;
  return p;
}
MatmulParams with(MatmulParams p, Activation act, bool bias, bool residual) {
  p.act = act, p.bias = bias, p.residual = residual;
  return p;
}
MatmulParams tiled(MatmulParams p, uint32_t rows, uint32_t cols4) {
  p.tiling.rows = rows, p.tiling.cols4 = cols4;
  return p;
}
MatmulParams loads32(MatmulParams p) {  // the variant for devices without 64-bit integers
  p.tiling.load64 = false;
  return p;
}
// Attention-like: `heads` products read column slices of packed [M][heads * K] activations.
MatmulParams heads(uint32_t heads, uint32_t m, uint32_t k, uint32_t n) {
  MatmulParams p = mm(m, k, n, WeightLayout::kNK);
  p.batch = heads;
  p.lda = heads * k, p.a_batch_stride = k;
  p.ldw = heads * k, p.w_batch_stride = k;
  return p;
}

class MatmulParity : public test::VkTest, public ::testing::WithParamInterface<Case> {};

TEST_P(MatmulParity, MatchesReference) {
  const Case c = GetParam();
  const MatmulParams& p = c.p;
  ASSERT_TRUE(validate(p).is_ok()) << validate(p).message();
  // Mesa 22.3's lavapipe offers shaderFloat16 only on x86-64 CPUs with F16C: not on arm64.
  if (p.tiling.variant == MatmulVariant::kTiledFp16 && !test::device().features().float16) {
    GTEST_SKIP() << "no shaderFloat16";
  }
  auto a = test::random_floats(p.a_floats(), 1, -1.f, 1.f);
  auto w = test::random_floats(p.w_floats(), 2, -1.f, 1.f);
  // fp16 storage: the device gets the halves; the reference the same values widened back.
  std::vector<float> w_device = w;
  if (p.fp16_weights) {
    std::vector<uint16_t> halves(w.size());
    floats_to_halves(w.data(), w.size(), halves.data());
    for (size_t i = 0; i < w.size(); ++i) w[i] = half_to_float(halves[i]);
    w_device.assign(halves.size() / 2, 0.f);  // w_floats() is a multiple of 4
    std::memcpy(w_device.data(), halves.data(), halves.size() * 2);
  }
  auto bias = test::random_floats(p.bias_floats(), 3, -1.f, 1.f);
  auto res = test::random_floats(p.r_floats(), 4, -1.f, 1.f);
  const std::vector<float> zeros(p.o_floats(), 0.f);
  vk::GraphBuilder g(test::device(), test::kernels());
  GuardedBuffer ga(g, "a", a.size(), a.data()), gw(g, "w", w_device.size(), w_device.data()), gb(g, "bias", bias.size(), bias.data());
  GuardedBuffer gr(g, "residual", res.size(), res.data()), go(g, "out", zeros.size(), zeros.data());
  const GuardedBuffer& result = c.in_place_residual ? gr : go;
  ASSERT_TRUE(record_matmul(g, p, ga.view(), gw.view(), gb.view(), gr.view(), result.view()).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());
  // Strided outputs leave gaps the op must not touch: the reference starts from the same contents.
  std::vector<float> want = c.in_place_residual ? res : zeros;
  matmul_reference(p, a.data(), w.data(), bias.data(), res.data(), want.data());
  // Tolerance: fp32 sums of K products of values in [-1, 1] against a double reference; the
  // error grows like sqrt(K) ulp of the partial sums. fp16 arithmetic rounds A and W to halves
  // and sums 16 products in fp16 (relative error ~1e-3 per chunk): 1e-5 NMSE, 5e-2 absolute.
  const bool fp16_math = p.tiling.variant == MatmulVariant::kTiledFp16;
  EXPECT_PARITY(result.read(**graph), want, fp16_math ? 1e-5 : 1e-11, fp16_math ? 5e-2 : 2e-5);
  EXPECT_TRUE(result.guards_intact(**graph));
}

const std::vector<Case> kCases = {
        Case{"tiny_nk", mm(7, 12, 8)},
        Case{"loads32_nk_gelu_residual", loads32(with(mm(21, 72, 36), Activation::kGelu, true, true))},
        Case{"loads32_kn_heads", loads32(heads(2, 7, 16, 8))},
        Case{"loads32_fp16_weights", [] {
               MatmulParams p = loads32(with(mm(9, 24, 20, WeightLayout::kKN), Activation::kNone, true, false));
               p.fp16_weights = true;
               return p;
             }()},
        Case{"odd_m_kn_bias_relu", with(mm(33, 64, 36, WeightLayout::kKN), Activation::kRelu, true, false)},
        Case{"odd_cols_gelu_residual", with(mm(5, 200, 100), Activation::kGelu, true, true)},
        Case{"residual_in_place", with(mm(19, 132, 20, WeightLayout::kKN), Activation::kRelu, true, true), true},
        Case{"single_row", with(mm(1, 16, 4), Activation::kSigmoid, true, false)},
        Case{"rows_129_kn", mm(129, 68, 44, WeightLayout::kKN)},
        Case{"heads_strided", heads(3, 9, 8, 12)},
        Case{"strided_out_rows", [] {
               MatmulParams p = with(mm(5, 8, 12), Activation::kNone, false, true);
               p.ldo = 20, p.ldr = 16;  // out rows leave 8 floats untouched
               return p;
             }()},
        Case{"tiling_1x1", tiled(with(mm(11, 40, 24), Activation::kElu, true, true), 1, 1)},
        Case{"tiling_8x4_kn", tiled(with(mm(13, 36, 40, WeightLayout::kKN), Activation::kNone, true, true), 8, 4)},
        Case{"tiling_3x3_odd", tiled(mm(10, 24, 28), 3, 3)},
        Case{"fp16_weights_nk_gelu", [] {
               MatmulParams p = with(mm(21, 72, 36), Activation::kGelu, true, true);
               p.fp16_weights = true;
               return p;
             }()},
        Case{"fp16_weights_kn_heads", [] {
               MatmulParams p = heads(2, 7, 16, 8);
               p.w_layout = WeightLayout::kKN, p.ldw = 32, p.w_batch_stride = 8;  // W [K][2 heads * N]
               p.fp16_weights = true;
               return p;
             }()},
        Case{"heads_kn_bias_tiling_2x4", [] {
               MatmulParams p = tiled(with(mm(6, 12, 16, WeightLayout::kKN), Activation::kNone, true, false), 2, 4);
               p.batch = 2, p.ldw = 20, p.w_batch_stride = 12 * 20, p.bias_batch_stride = 16;
               return p;
             }()},
        // Subgroup tiles: more columns than N / 4 (clamped loads), every compiled tile shape.
        Case{"sg_tile_2x8_narrow", tiled(with(mm(23, 32, 12), Activation::kRelu, true, true), 2, 8)},
        Case{"sg_tile_4x8_kn", tiled(with(mm(40, 44, 72, WeightLayout::kKN), Activation::kNone, true, false), 4, 8)},
        Case{"sg_tile_8x4_heads", tiled(heads(2, 17, 16, 24), 8, 4)},
        Case{"sg_tile_4x2", tiled(mm(9, 20, 8), 4, 2)},
        Case{"sg_tile_4x1_kn", tiled(mm(70, 8, 12, WeightLayout::kKN), 4, 1)},
        Case{"sg_tile_8x2_residual", tiled(with(mm(31, 16, 16), Activation::kNone, false, true), 8, 2)}};

// Every case through every variant. The loop kernel cannot take tiles wider than 4 vec4s, the
// subgroup kernel only its compiled tiles, and the fp16 kernels read fp32 or fp16 weights alike:
// a tile a variant lacks falls back to that variant's default.
std::vector<Case> cases_for(MatmulVariant v) {
  static const uint32_t sg_tiles[][2] = {{4, 4}, {2, 8}, {4, 8}, {8, 4}, {4, 2}, {2, 4}, {4, 1}, {8, 2}};
  std::vector<Case> out;
  for (Case c : kCases) {
    if (v == MatmulVariant::kSubgroup && c.p.fp16_weights) continue;  // fp32 weights only
    MatmulTiling& t = c.p.tiling;
    t.variant = v;
    bool has = false;
    for (const auto& st : sg_tiles) has = has || (st[0] == t.rows && st[1] == t.cols4);
    if (v == MatmulVariant::kSubgroup && !has) t.rows = t.cols4 = 0;
    if (v == MatmulVariant::kLoop && t.cols4 > 4) t.rows = t.cols4 = 0;
    out.push_back(c);
  }
  return out;
}

auto case_name = [](const ::testing::TestParamInfo<Case>& i) { return std::string(i.param.name); };
INSTANTIATE_TEST_SUITE_P(Loop, MatmulParity, ::testing::ValuesIn(cases_for(MatmulVariant::kLoop)), case_name);
INSTANTIATE_TEST_SUITE_P(Subgroup, MatmulParity, ::testing::ValuesIn(cases_for(MatmulVariant::kSubgroup)), case_name);
INSTANTIATE_TEST_SUITE_P(Tiled, MatmulParity, ::testing::ValuesIn(cases_for(MatmulVariant::kTiled)), case_name);
INSTANTIATE_TEST_SUITE_P(TiledFp16, MatmulParity, ::testing::ValuesIn(cases_for(MatmulVariant::kTiledFp16)), case_name);

// The variant each profile picks.
TEST(MatmulVariantChoice, FollowsTheProfile) {
  vk::DeviceFeatures f;
  f.subgroup_shuffle = true, f.subgroup_size = 8, f.float16 = true;
  vk::KernelProfile cpu;
  MatmulParams p = mm(64, 64, 64);
  EXPECT_EQ(matmul_variant(p, cpu, f), MatmulVariant::kSubgroup);
  p.fp16_weights = true;
  EXPECT_EQ(matmul_variant(p, cpu, f), MatmulVariant::kLoop);
  vk::KernelProfile gpu = vk::default_kernel_profile(false, f);
  EXPECT_EQ(matmul_variant(p, gpu, f), MatmulVariant::kTiledFp16);
  p.fp16_weights = false;
  EXPECT_EQ(matmul_variant(p, gpu, f), MatmulVariant::kTiled);
  f.subgroup_shuffle = false;
  EXPECT_EQ(matmul_variant(p, cpu, f), MatmulVariant::kLoop);
  p.tiling.variant = MatmulVariant::kTiled;
  EXPECT_EQ(matmul_variant(p, cpu, f), MatmulVariant::kTiled);
}

TEST(MatmulValidation, RejectsBadParameters) {
  EXPECT_EQ(validate(mm(4, 6, 8)).code(), StatusCode::kInvalidArgument);   // K % 4
  EXPECT_EQ(validate(mm(4, 8, 6)).code(), StatusCode::kInvalidArgument);   // N % 4
  EXPECT_EQ(validate(mm(0, 8, 8)).code(), StatusCode::kInvalidArgument);
  MatmulParams p = mm(4, 8, 8);
  p.lda = 6;
  EXPECT_EQ(validate(p).code(), StatusCode::kInvalidArgument);
  p = mm(4, 8, 8);
  p.tiling.rows = 17;
  EXPECT_EQ(validate(p).code(), StatusCode::kInvalidArgument);
  p = mm(4, 8, 8);
  p.tiling.cols4 = 9;
  EXPECT_EQ(validate(p).code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(validate(mm(4, 8, 8)).is_ok());
}

// A device that pretends bindings stop at 4 KiB: the op must split the rows over dispatches.
TEST(MatmulSplit, RowsBeyondOneBindingAreSplit) {
  test::SmallBindingDevice dev(4096);
  ASSERT_TRUE(dev.ok()) << dev.error;
  MatmulParams p = with(mm(53, 20, 12, WeightLayout::kKN), Activation::kRelu, true, true);  // A: 4240 bytes
  p.ldo = 24, p.ldr = 16;  // out 5064 bytes, residual 3376
  auto a = test::random_floats(p.a_floats(), 1, -1.f, 1.f), w = test::random_floats(p.w_floats(), 2, -1.f, 1.f);
  auto bias = test::random_floats(p.bias_floats(), 3, -1.f, 1.f), res = test::random_floats(p.r_floats(), 4, -1.f, 1.f);
  std::vector<float> zeros(p.o_floats(), 0.f);
  vk::GraphBuilder g(*dev.ctx, *dev.kernels);
  vk::TensorId ta = g.tensor("a", a.size() * 4, vk::MemoryCategory::kState, a.data());
  vk::TensorId tw = g.tensor("w", w.size() * 4, vk::MemoryCategory::kState, w.data());
  vk::TensorId tb = g.tensor("bias", bias.size() * 4, vk::MemoryCategory::kState, bias.data());
  vk::TensorId tr = g.tensor("res", res.size() * 4, vk::MemoryCategory::kState, res.data());
  vk::TensorId to = g.tensor("out", zeros.size() * 4, vk::MemoryCategory::kState, zeros.data());
  ASSERT_TRUE(record_matmul(g, p, ta, tw, tb, tr, to).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  EXPECT_GT((*graph)->footprint().dispatches, 1u);
  ASSERT_TRUE((*graph)->run(0).is_ok());
  std::vector<float> got(zeros.size()), want = zeros;
  ASSERT_TRUE((*graph)->download(to, got.data(), got.size() * 4).is_ok());
  matmul_reference(p, a.data(), w.data(), bias.data(), res.data(), want.data());
  EXPECT_PARITY(got, want, 1e-11, 2e-5);
  EXPECT_EQ(dev.ctx->validation_errors(), 0u);
}

TEST(MatmulTiling, DefaultColumnsFollowN) {
  EXPECT_EQ(MatmulTiling{}.cols4_for(768), 4u);
  EXPECT_EQ(MatmulTiling{}.cols4_for(64), 4u);
  EXPECT_EQ(MatmulTiling{}.cols4_for(36), 3u);
  EXPECT_EQ(MatmulTiling{}.cols4_for(20), 2u);
  EXPECT_EQ((MatmulTiling{4, 1, true}.cols4_for(768)), 1u);
}

}  // namespace
}  // namespace ep::ops
