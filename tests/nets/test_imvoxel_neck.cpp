// The occupancy neck (IndoorImVoxelNeck) and head on the device against a CPU chain of the
// op references, at small widths with random folded weights; and its plan-only loading.
#include <gtest/gtest.h>

#include <map>
#include <tuple>
#include <random>
#include <vector>

#include "embodied/nets/imvoxel_neck.h"
#include "embodied/ops/conv3d.h"
#include "embodied/ops/dense_grid.h"
#include "embodied/ops/half.h"
#include "support/parity.h"
#include "support/vk_fixture.h"

namespace ep::nets {
namespace {

struct Weights {
  MapTensorSource src;
  std::map<std::string, std::vector<float>> w, b;
  void conv(const std::string& prefix, std::vector<uint64_t> shape, uint32_t seed, bool bias = true) {
    uint64_t n = 1;
    for (uint64_t d : shape) n *= d;
    const uint64_t fan = n / (prefix.find("up_block") != std::string::npos && prefix.back() == '0' ? shape[1] : shape[0]);
    auto v = test::random_floats(n, seed, -1.f, 1.f);
    for (float& x : v) x *= 1.6f / std::sqrt(float(fan));
    w[prefix] = v;
    src.put(prefix + ".weight", shape, v);
    const uint64_t cout = prefix.find("up_block") != std::string::npos && prefix.back() == '0' ? shape[1] : shape[0];
    b[prefix] = bias ? test::random_floats(cout, seed + 1000, -0.1f, 0.1f) : std::vector<float>(cout, 0.f);
    if (bias) src.put(prefix + ".bias", {cout}, b[prefix]);
  }
};

std::vector<float> ref_conv(const ops::Conv3dShape& s, ops::Activation act, ops::Residual r, const std::vector<float>& in,
                            const std::vector<float>& w, const std::vector<float>& b, const std::vector<float>* res) {
  ops::Conv3dOptions o;
  o.act = act;
  o.residual = r;
  std::vector<float> out(uint64_t(s.cout) * s.out_x() * s.out_y() * s.out_z());
  ops::conv3d_reference(s, o, in.data(), w.data(), b.data(), res ? res->data() : nullptr, out.data());
  return out;
}

ops::Conv3dShape shp(uint32_t cin, uint32_t x, uint32_t y, uint32_t z, uint32_t cout, uint32_t k, uint32_t stride) {
  ops::Conv3dShape s;
  s.cin = cin, s.x = x, s.y = y, s.z = z, s.cout = cout, s.kernel = k, s.stride = stride, s.pad = k / 2;
  return s;
}

// (fp16 weights, Winograd for the stride-1 3x3x3 layers)
class Neck : public test::VkTest, public ::testing::WithParamInterface<std::tuple<bool, bool>> {};

TEST_P(Neck, MatchesTheChainOfReferences) {
  const auto [fp16, winograd] = GetParam();
  constexpr uint32_t C = 8, O = 4, K = 9, X = 8, Y = 8, Z = 4;
  Weights wt;
  const std::string p = "neck_3d.";
  wt.conv(p + "down_layer_0.0.conv1", {C, C, 3, 3, 3}, 1);
  wt.conv(p + "down_layer_0.0.conv2", {C, C, 3, 3, 3}, 2);
  wt.conv(p + "down_layer_1.0.conv1", {2 * C, C, 3, 3, 3}, 3);
  wt.conv(p + "down_layer_1.0.conv2", {2 * C, 2 * C, 3, 3, 3}, 4);
  wt.conv(p + "down_layer_1.0.downsample.0", {2 * C, C, 1, 1, 1}, 5);
  wt.conv(p + "down_layer_2.0.conv1", {4 * C, 2 * C, 3, 3, 3}, 6);
  wt.conv(p + "down_layer_2.0.conv2", {4 * C, 4 * C, 3, 3, 3}, 7);
  wt.conv(p + "down_layer_2.0.downsample.0", {4 * C, 2 * C, 1, 1, 1}, 8);
  wt.conv(p + "up_block_1.0", {2 * C, C, 2, 2, 2}, 9);
  wt.conv(p + "up_block_1.3", {C, C, 3, 3, 3}, 10);
  wt.conv(p + "up_block_2.0", {4 * C, 2 * C, 2, 2, 2}, 11);
  wt.conv(p + "up_block_2.3", {2 * C, 2 * C, 3, 3, 3}, 12);
  wt.conv(p + "out_block_0.0", {O, C, 3, 3, 3}, 13);
  wt.conv("bbox_head.occ.0", {K, O, 1, 1, 1}, 14, false);
  if (fp16 && !winograd) {  // the reference sees the stored halves (with Winograd: of the transformed weights)
    for (auto& [name, v] : wt.w) {
      for (float& x : v) x = ops::half_to_float(ops::float_to_half(x));
    }
  }

  auto spec = infer_imvoxel_neck_spec(wt.src);
  ASSERT_TRUE(spec.has_value()) << spec.status().message();
  EXPECT_EQ(spec->in_channels, C);
  EXPECT_EQ(spec->out_channels, O);
  EXPECT_EQ(spec->blocks, (std::vector<uint32_t>{1, 1, 1}));
  spec->x = X, spec->y = Y, spec->z = Z;
  spec->fp16_weights = fp16;
  spec->winograd = winograd;

  const uint64_t cells = uint64_t(X) * Y * Z;
  auto input = test::random_floats(C * cells, 42, 0.f, 1.f);
  std::vector<float> in4(ops::conv3d_volume_bytes(C, X, Y, Z) / 4);
  ops::cxyz_to_c4(C, cells, input.data(), in4.data());

  vk::GraphBuilder g(test::device(), test::kernels());
  WeightStore store;
  auto neck = ImVoxelNeck::load(g, store, wt.src, *spec);
  ASSERT_TRUE(neck.has_value()) << neck.status().message();
  EXPECT_EQ(neck->winograd_layers(), winograd ? 7u : 0u);  // every stride-1 3x3x3 layer
  EXPECT_EQ(neck->gemm_layers(), winograd ? 6u : 0u);      // and the stride-2 ones, shortcuts and transposed ones
  auto head = OccupancyHead::load(g, store, wt.src, O, X, Y, Z, fp16);
  ASSERT_TRUE(head.has_value()) << head.status().message();
  auto tin = g.tensor("input", in4.size() * 4, vk::MemoryCategory::kState, in4.data());
  auto tout = g.tensor("out0", neck->output_bytes(), vk::MemoryCategory::kState);
  auto tx1 = g.tensor("x1", neck->level_bytes(1), vk::MemoryCategory::kState);
  auto tup1 = g.tensor("up1", neck->level_bytes(0), vk::MemoryCategory::kState);
  auto tlog = g.tensor("logits", head->logits_bytes(), vk::MemoryCategory::kState);
  auto tlab = g.tensor("labels", cells * 4, vk::MemoryCategory::kState);
  NeckTaps taps;
  taps.x[1] = tx1;
  taps.up[1] = tup1;
  ASSERT_TRUE(neck->record(g, tin, tout, &taps).is_ok());
  ASSERT_TRUE(head->record(g, tout, tlog, tlab).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());

  // The chain of references.
  using A = ops::Activation;
  using R = ops::Residual;
  auto& w = wt.w;
  auto& b = wt.b;
  auto h0 = ref_conv(shp(C, X, Y, Z, C, 3, 1), A::kRelu, R::kNone, input, w[p + "down_layer_0.0.conv1"], b[p + "down_layer_0.0.conv1"], nullptr);
  auto x0 = ref_conv(shp(C, X, Y, Z, C, 3, 1), A::kRelu, R::kBeforeActivation, h0, w[p + "down_layer_0.0.conv2"], b[p + "down_layer_0.0.conv2"], &input);
  auto h1 = ref_conv(shp(C, X, Y, Z, 2 * C, 3, 2), A::kRelu, R::kNone, x0, w[p + "down_layer_1.0.conv1"], b[p + "down_layer_1.0.conv1"], nullptr);
  auto d1 = ref_conv(shp(C, X, Y, Z, 2 * C, 1, 2), A::kNone, R::kNone, x0, w[p + "down_layer_1.0.downsample.0"], b[p + "down_layer_1.0.downsample.0"], nullptr);
  auto x1 = ref_conv(shp(2 * C, X / 2, Y / 2, Z / 2, 2 * C, 3, 1), A::kRelu, R::kBeforeActivation, h1, w[p + "down_layer_1.0.conv2"], b[p + "down_layer_1.0.conv2"], &d1);
  auto h2 = ref_conv(shp(2 * C, X / 2, Y / 2, Z / 2, 4 * C, 3, 2), A::kRelu, R::kNone, x1, w[p + "down_layer_2.0.conv1"], b[p + "down_layer_2.0.conv1"], nullptr);
  auto d2 = ref_conv(shp(2 * C, X / 2, Y / 2, Z / 2, 4 * C, 1, 2), A::kNone, R::kNone, x1, w[p + "down_layer_2.0.downsample.0"], b[p + "down_layer_2.0.downsample.0"], nullptr);
  auto x2 = ref_conv(shp(4 * C, X / 4, Y / 4, Z / 4, 4 * C, 3, 1), A::kRelu, R::kBeforeActivation, h2, w[p + "down_layer_2.0.conv2"], b[p + "down_layer_2.0.conv2"], &d2);
  auto u2 = ref_conv(ops::conv_transpose3d_shape(4 * C, X / 4, Y / 4, Z / 4, 2 * C), A::kRelu, R::kNone, x2, w[p + "up_block_2.0"], b[p + "up_block_2.0"], nullptr);
  auto y1 = ref_conv(shp(2 * C, X / 2, Y / 2, Z / 2, 2 * C, 3, 1), A::kRelu, R::kAfterActivation, u2, w[p + "up_block_2.3"], b[p + "up_block_2.3"], &x1);
  auto u1 = ref_conv(ops::conv_transpose3d_shape(2 * C, X / 2, Y / 2, Z / 2, C), A::kRelu, R::kNone, y1, w[p + "up_block_1.0"], b[p + "up_block_1.0"], nullptr);
  auto up1 = ref_conv(shp(C, X, Y, Z, C, 3, 1), A::kRelu, R::kNone, u1, w[p + "up_block_1.3"], b[p + "up_block_1.3"], nullptr);
  auto y0 = ref_conv(shp(C, X, Y, Z, C, 3, 1), A::kRelu, R::kAfterActivation, u1, w[p + "up_block_1.3"], b[p + "up_block_1.3"], &x0);
  auto out0 = ref_conv(shp(C, X, Y, Z, O, 3, 1), A::kRelu, R::kNone, y0, w[p + "out_block_0.0"], b[p + "out_block_0.0"], nullptr);
  auto logits = ref_conv(shp(O, X, Y, Z, K, 1, 1), A::kNone, R::kNone, out0, w["bbox_head.occ.0"], b["bbox_head.occ.0"], nullptr);
  std::vector<uint32_t> labels(cells);
  ops::channel_argmax_reference(K, cells, logits.data(), labels.data());

  auto read_volume = [&](vk::TensorId t, uint32_t c, uint64_t n) {
    std::vector<float> v4(ops::conv3d_volume_bytes(c, uint32_t(n), 1, 1) / 4), v(c * n);
    EXPECT_TRUE((*graph)->download(t, v4.data(), v4.size() * 4).is_ok());
    ops::c4_to_cxyz(c, n, v4.data(), v.data());
    return v;
  };
  // fp32 through eight convolutions of up to 16 * 27 terms; with halves of the transformed
  // weights, their rounding (2^-11 relative each) through the chain.
  const double nmse = fp16 && winograd ? 1e-5 : 1e-10, abs_tol = fp16 && winograd ? 2e-2 : 1e-4;
  EXPECT_PARITY(read_volume(tx1, 2 * C, cells / 8), x1, nmse, abs_tol);
  EXPECT_PARITY(read_volume(tup1, C, cells), up1, nmse, abs_tol);
  EXPECT_PARITY(read_volume(tout, O, cells), out0, nmse, abs_tol);
  EXPECT_PARITY(read_volume(tlog, K, cells), logits, nmse, abs_tol);
  std::vector<uint32_t> got(cells);
  ASSERT_TRUE((*graph)->download(tlab, got.data(), cells * 4).is_ok());
  uint32_t same = 0;
  for (uint64_t i = 0; i < cells; ++i) same += got[i] == labels[i];
  EXPECT_GE(same, cells - (fp16 && winograd ? 8 : 2)) << "argmax differs beyond near-ties";
}

INSTANTIATE_TEST_SUITE_P(Nets, Neck, ::testing::Combine(::testing::Bool(), ::testing::Bool()));

TEST(NeckPlan, PlanOnlyLoadReadsNoWeights) {
  // A source that has shapes but no data: a plan-only store must not ask for the data.
  class ShapesOnly : public TensorSource {
   public:
    std::map<std::string, std::vector<uint64_t>, std::less<>> shapes;
    bool has(std::string_view n) const override { return shapes.count(std::string(n)) > 0; }
    Expected<HostTensor> get(std::string_view n) const override {
      return Status::error(StatusCode::kFailedPrecondition, "read of '%.*s' in a plan", int(n.size()), n.data());
    }
    Expected<std::vector<uint64_t>> shape(std::string_view n) const override {
      auto it = shapes.find(n);
      if (it == shapes.end()) return Status(StatusCode::kNotFound, "no such tensor");
      return it->second;
    }
  } src;
  const uint64_t C = 768;
  const std::string p = "neck_3d.";
  src.shapes[p + "down_layer_0.0.conv1.weight"] = {C, C, 3, 3, 3};
  src.shapes[p + "down_layer_0.0.conv2.weight"] = {C, C, 3, 3, 3};
  src.shapes[p + "out_block_0.0.weight"] = {128, C, 3, 3, 3};
  auto spec = infer_imvoxel_neck_spec(src);
  ASSERT_TRUE(spec.has_value()) << spec.status().message();
  EXPECT_EQ(spec->blocks, (std::vector<uint32_t>{1}));
  vk::GraphBuilder g(test::device(), test::kernels());
  WeightStore store(true);
  auto neck = ImVoxelNeck::load(g, store, src, *spec);
  ASSERT_TRUE(neck.has_value()) << neck.status().message();
  EXPECT_EQ(neck->weight_bytes(), store.bytes());
  EXPECT_GT(store.bytes(), 2 * C * C * 27 * 4);  // two 768^2 x 27 kernels in fp32, plus out_block_0
  auto input = g.tensor("input", neck->input_bytes(), vk::MemoryCategory::kActivations);
  auto out = g.tensor("out", neck->output_bytes(), vk::MemoryCategory::kActivations);
  ASSERT_TRUE(neck->record(g, input, out).is_ok());
  auto plan = g.plan();
  ASSERT_TRUE(plan.has_value()) << plan.status().message();
  EXPECT_GE(plan->footprint.bytes[int(vk::MemoryCategory::kWeights)], store.bytes());
  EXPECT_LE(plan->largest_binding, test::device().limits().max_storage_buffer_range);
  // Three layers; a 63.7 MB kernel is one chunk under a 128 MiB binding, several under less.
  EXPECT_GE(plan->footprint.dispatches, 3u);
}

}  // namespace
}  // namespace ep::nets
