#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <map>
#include <random>
#include <vector>

#include "embodied/ops/kernel_map.h"
#include "embodied/ops/sparse_conv.h"
#include "embodied/ops/voxel_hash.h"
#include "support/parity.h"
#include "support/vk_fixture.h"

namespace ep::ops {
namespace {

constexpr uint32_t kIn = 0, kRows = 1, kNew = 2, kBase = 3, kOverflow = 4, kCoarseRows = 5, kCoarseNew = 6, kWords = 8;

struct SparseCase {
  uint32_t kernel;   // 3, 2 or 1
  bool strided;      // output = strided set of the input (step 2), else the input set itself
  uint32_t cin, cout;
  Activation act;
  bool residual;
  SparseConvTile tile;
  bool shared = true;
  bool identity = false;  // kernel 1 on the same rows without a map
  bool texel = true;      // the instantiations below run every case on both read paths
  SparseConvParams::Algorithm algorithm = SparseConvParams::Algorithm::kFused;
};

class SparseConvParity : public test::VkTest, public ::testing::WithParamInterface<SparseCase> {};

// Points on a small lattice make a surface-like voxel set with neighbours; the device builds
// the sets, the kernel map and the convolution, all checked against the CPU references.
TEST_P(SparseConvParity, KernelMapAndConvolutionMatchReference) {
  const SparseCase c = GetParam();
  const uint32_t n_points = 1500, cap = 2048;
  std::mt19937 rng(c.kernel * 100 + c.cin);
  std::uniform_int_distribution<int> cell(-12, 12);
  std::vector<float> pts(n_points * 4, 0.f);
  for (uint32_t i = 0; i < n_points; ++i) {
    const int plane = i % 3;  // three orthogonal sheets
    for (int a = 0; a < 3; ++a) pts[i * 4 + a] = (a == plane ? 0 : cell(rng)) * 0.01f + 0.004f;
  }

  VoxelizeParams vp;
  vp.point_capacity = n_points;
  vp.row_capacity = cap;
  VoxelSetReference in_set;
  voxelize_reference(vp, pts.data(), n_points, &in_set);
  std::vector<Coord> out_coords = in_set.coords;
  if (c.strided) strided_set_reference(2, in_set.coords, &out_coords);
  std::map<Coord, uint32_t> in_map;
  for (uint32_t r = 0; r < in_set.coords.size(); ++r) in_map[in_set.coords[r]] = r;
  KernelMapParams kp{c.kernel, 1, cap, c.strided ? kCoarseRows : kRows};
  std::vector<uint32_t> nbr_ref;
  kernel_map_reference(kp, out_coords, in_map, &nbr_ref);

  SparseConvParams sp;
  sp.volume = kp.volume();
  sp.cin = c.cin;
  sp.cout = c.cout;
  sp.act = c.act;
  sp.residual = c.residual;
  sp.out_capacity = cap;
  sp.out_count_index = kp.out_count_index;
  sp.tile = c.tile;
  sp.shared_weights = c.shared;
  sp.identity = c.identity;
  sp.texel = c.texel;
  sp.algorithm = c.algorithm;
  const uint32_t rows_in = uint32_t(in_set.coords.size()), rows_out = uint32_t(out_coords.size());
  auto feats = test::random_floats(size_t(rows_in) * c.cin, 3);
  auto w = test::random_floats(size_t(sp.volume) * c.cin * c.cout, 4, -0.3f, 0.3f);
  auto b = test::random_floats(c.cout, 5);
  auto res = test::random_floats(size_t(rows_out) * c.cout, 6);
  std::vector<float> want(size_t(rows_out) * c.cout);
  sparse_conv_reference(sp, nbr_ref, feats.data(), w.data(), b.data(), res.data(), want.data());

  // Device: padded feature rows.
  const uint32_t c4in = (c.cin + 3) / 4, c4out = (c.cout + 3) / 4;
  std::vector<float> feats4(size_t(cap) * c4in * 4, 0.f), res4(size_t(cap) * c4out * 4, 0.f);
  for (uint32_t r = 0; r < rows_in; ++r)
    for (uint32_t i = 0; i < c.cin; ++i) feats4[(size_t(r) * c4in * 4) + i] = feats[size_t(r) * c.cin + i];
  for (uint32_t r = 0; r < rows_out; ++r)
    for (uint32_t i = 0; i < c.cout; ++i) res4[(size_t(r) * c4out * 4) + i] = res[size_t(r) * c.cout + i];
  std::vector<float> pw(sparse_conv_packed_weight_floats(sp)), pb(sparse_conv_packed_bias_floats(sp));
  ASSERT_TRUE(pack_sparse_conv_weights(sp, w.data(), b.data(), pw, pb).is_ok());

  vk::GraphBuilder g(test::device(), test::kernels());
  std::vector<uint32_t> counts(kWords, 0);
  counts[kIn] = n_points;
  auto tcounts = g.tensor("counts", kWords * 4, vk::MemoryCategory::kState, counts.data());
  auto tpts = g.tensor("points", n_points * 16, vk::MemoryCategory::kState, pts.data());
  auto coords = g.tensor("coords", cap * 16, vk::MemoryCategory::kState);
  auto vfeats = g.tensor("voxel feats", cap * 16, vk::MemoryCategory::kState);
  auto coarse = g.tensor("coarse", cap * 16, vk::MemoryCategory::kState);
  auto table = [&]() {
    VoxelTable t;
    t.slots = voxel_table_slots(cap, n_points);
    t.keys = g.tensor("keys", VoxelTable::key_bytes(t.slots), vk::MemoryCategory::kState);
    t.vals = g.tensor("vals", VoxelTable::word_bytes(t.slots), vk::MemoryCategory::kState);
    t.rows = g.tensor("rows", VoxelTable::word_bytes(t.slots), vk::MemoryCategory::kState);
    return t;
  };
  VoxelTable t_in = table(), t_out = table();
  VoxelScratch s{g.tensor("slots", cap * 4, vk::MemoryCategory::kActivations),
                 g.tensor("flags", cap * 4, vk::MemoryCategory::kActivations),
                 g.tensor("prefix", cap * 4, vk::MemoryCategory::kActivations),
                 g.tensor("blocks", 64, vk::MemoryCategory::kActivations)};
  record_voxel_table_clear(g, t_in);
  ASSERT_TRUE(record_voxelize(g, vp, tpts, t_in, s, coords, vfeats, tcounts, {kIn, kRows, kNew, kBase, kOverflow}).is_ok());
  if (c.strided) {
    ASSERT_TRUE(record_strided_set(g, {2, cap, cap}, coords, t_out, s, coarse, tcounts,
                                   {kRows, kCoarseRows, kCoarseNew, 0xFFFFFFFFu, kOverflow}).is_ok());
  }
  auto nbr = g.tensor("nbr", uint64_t(cap) * sp.volume * 4, vk::MemoryCategory::kState);
  ASSERT_TRUE(record_kernel_map(g, kp, c.strided ? coarse : coords, t_in, nbr, tcounts).is_ok());
  test::GuardedBuffer gin(g, "in", feats4.size(), feats4.data()), gres(g, "res", res4.size(), res4.data());
  test::GuardedBuffer gw(g, "w", pw.size(), pw.data()), gb(g, "b", pb.size(), pb.data()), gout(g, "out", res4.size());
  // The path the case asks for is the one that runs (the texel one fits every case here).
  ASSERT_EQ(sparse_conv_texel_path(test::device().limits(), test::device().features(), sp, gin.view().offset,
                                   g.tensor_bytes(gin.view().tensor) - gin.view().offset, gw.view().offset),
            c.texel && test::device().features().texel_rgba32f);
  ASSERT_TRUE(record_sparse_conv(g, sp, gin.view(), nbr, gw.view(), gb.view(), gres.view(), gout.view(), tcounts).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());

  std::vector<uint32_t> nbr_got(size_t(rows_out) * sp.volume);
  ASSERT_TRUE((*graph)->download(nbr, nbr_got.data(), nbr_got.size() * 4).is_ok());
  ASSERT_EQ(nbr_got, nbr_ref);
  std::vector<float> got4 = gout.read(**graph), got(want.size());
  for (uint32_t r = 0; r < rows_out; ++r)
    for (uint32_t i = 0; i < c.cout; ++i) got[size_t(r) * c.cout + i] = got4[size_t(r) * c4out * 4 + i];
  // Rows past the device count are never written.
  for (size_t i = size_t(rows_out) * c4out * 4; i < got4.size(); ++i) {
    uint32_t bits;
    std::memcpy(&bits, &got4[i], 4);
    ASSERT_EQ(bits, test::GuardedBuffer::kSentinel) << "row past the count written at float " << i;
  }
  // fp32 sums of up to 27 x cin terms against a double reference.
  EXPECT_PARITY(got, want, 1e-10, 1e-4);
  EXPECT_TRUE(gout.guards_intact(**graph));
}

std::vector<SparseCase> cases(bool texel) {
  std::vector<SparseCase> v = {SparseCase{3, false, 8, 16, Activation::kRelu, false, {}},       // submanifold
      SparseCase{3, false, 16, 16, Activation::kNone, true, {}},       // + residual
      SparseCase{3, true, 4, 12, Activation::kNone, false, {}},        // strided 3^3
      SparseCase{1, true, 8, 8, Activation::kNone, false, {}},         // corner-child downsample
      SparseCase{2, true, 8, 4, Activation::kElu, false, {}},          // kernel 2 stride 2
      SparseCase{3, false, 3, 5, Activation::kRelu, false, {}},        // xyz input, odd channels
      SparseCase{3, false, 8, 16, Activation::kRelu, true, {1, 4}},    // forced tiles
      SparseCase{3, false, 8, 16, Activation::kRelu, true, {4, 1}},
      SparseCase{3, false, 8, 16, Activation::kRelu, true, {2, 4}},
      SparseCase{3, true, 8, 16, Activation::kRelu, false, {}, false},  // no shuffles
      SparseCase{1, false, 16, 20, Activation::kNone, false, {}, true, true}};
  for (SparseCase& c : v) c.texel = texel;
  return v;
}

// The gather-GEMM-scatter form on every case it takes (kernel maps of volume > 1).
std::vector<SparseCase> gather_gemm_cases(bool texel) {
  std::vector<SparseCase> v;
  for (SparseCase c : cases(texel)) {
    if (c.kernel == 1 || !c.shared) continue;
    c.algorithm = SparseConvParams::Algorithm::kGatherGemm;
    v.push_back(c);
  }
  SparseCase wide{3, false, 12, 40, Activation::kElu, true, {}};  // two output blocks of 4 x 8
  wide.texel = texel;
  wide.algorithm = SparseConvParams::Algorithm::kGatherGemm;
  v.push_back(wide);
  return v;
}

INSTANTIATE_TEST_SUITE_P(Texel, SparseConvParity, ::testing::ValuesIn(cases(true)));
INSTANTIATE_TEST_SUITE_P(Storage, SparseConvParity, ::testing::ValuesIn(cases(false)));
INSTANTIATE_TEST_SUITE_P(GatherGemmTexel, SparseConvParity, ::testing::ValuesIn(gather_gemm_cases(true)));
INSTANTIATE_TEST_SUITE_P(GatherGemmStorage, SparseConvParity, ::testing::ValuesIn(gather_gemm_cases(false)));

// kAuto: the gather-GEMM form from 128 input channels on a surface's map, from 256 on a map of
// generated children; 1x1 and identity convolutions are always fused; a forced form stays.
TEST(SparseConvAlgorithm, AutomaticChoiceFollowsChannelsAndMapKind) {
  using A = SparseConvParams::Algorithm;
  SparseConvParams p;
  p.volume = 27;
  p.cin = 64;
  EXPECT_EQ(sparse_conv_algorithm(p), A::kFused);
  p.cin = 128;
  EXPECT_EQ(sparse_conv_algorithm(p), A::kGatherGemm);
  p.generated_map = true;
  EXPECT_EQ(sparse_conv_algorithm(p), A::kFused);
  p.cin = 256;
  EXPECT_EQ(sparse_conv_algorithm(p), A::kGatherGemm);
  p.algorithm = A::kFused;
  EXPECT_EQ(sparse_conv_algorithm(p), A::kFused);
  p.algorithm = A::kGatherGemm;
  p.volume = 1;
  EXPECT_EQ(sparse_conv_algorithm(p), A::kFused);
}

// The texel path is taken only where it fits; everything else falls back to storage buffers.
TEST(SparseConvTexelPath, FallsBackWhereTexelViewsDoNotFit) {
  vk::DeviceLimits lim;
  lim.max_texel_buffer_elements = 1u << 20;
  lim.min_texel_offset_alignment = 64;
  vk::DeviceFeatures f;
  f.texel_rgba32f = true;
  SparseConvParams p;
  p.volume = 27;
  p.cin = 64;
  p.cout = 64;
  p.out_capacity = 1000;
  const uint64_t in = 1000 * 16 * 16;  // 1000 rows of 16 texels
  EXPECT_TRUE(sparse_conv_texel_path(lim, f, p, 256, in, 512));
  SparseConvParams off = p;
  off.texel = false;
  EXPECT_FALSE(sparse_conv_texel_path(lim, f, off, 256, in, 512));
  vk::DeviceFeatures no_texels = f;
  no_texels.texel_rgba32f = false;
  EXPECT_FALSE(sparse_conv_texel_path(lim, no_texels, p, 256, in, 512));
  EXPECT_FALSE(sparse_conv_texel_path(lim, f, p, 16, in, 512));    // misaligned input
  EXPECT_FALSE(sparse_conv_texel_path(lim, f, p, 256, in, 48));    // misaligned weights
  EXPECT_FALSE(sparse_conv_texel_path(lim, f, p, 256, in + 4, 512));  // not whole texels
  vk::DeviceLimits small = lim;
  small.max_texel_buffer_elements = in / 16 - 1;                   // the input does not fit
  EXPECT_FALSE(sparse_conv_texel_path(small, f, p, 0, in, 0));
  // Weights split over dispatches: fine while one block fits and blocks stay aligned.
  const SparseConvTile t = sparse_conv_tile(p);
  const uint64_t block_texels = uint64_t(27) * 16 * t.ocv * 4;
  small.max_texel_buffer_elements = std::max<uint64_t>(block_texels, in / 16);
  EXPECT_TRUE(sparse_conv_texel_path(small, f, p, 0, in, 0));
  small.max_texel_buffer_elements = block_texels - 1;              // one block does not fit
  EXPECT_FALSE(sparse_conv_texel_path(small, f, p, 0, 64, 0));
}

}  // namespace
}  // namespace ep::ops
