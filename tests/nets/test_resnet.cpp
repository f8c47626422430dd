#include <gtest/gtest.h>

#include <vector>

#include "embodied/nets/resnet.h"
#include "embodied/ops/conv2d.h"
#include "resnet_cpu.h"
#include "support/parity.h"
#include "support/vk_fixture.h"

namespace ep::nets {
namespace {

class ResNetParity : public test::VkTest {};

// The network's levels and the FPN P2 path on top against the NCHW CPU composition of the op
// references.
void expect_stages_and_fpn_match(const ResNetSpec& spec) {
  MapTensorSource src;
  test::add_random_resnet(src, spec, 5);
  test::add_random_fpn(src, spec, 8, 6);
  auto inferred = infer_resnet_spec(src);
  ASSERT_TRUE(inferred.has_value()) << inferred.status().message();
  EXPECT_EQ(inferred->planes, spec.planes);
  EXPECT_EQ(inferred->blocks, spec.blocks);
  EXPECT_EQ(inferred->stem_channels, spec.stem_channels);

  test::CpuMap image{3, spec.height, spec.width, test::random_floats(3 * spec.height * spec.width, 9, -2.f, 2.f)};
  const auto want = test::resnet_cpu(src, spec, image);
  const auto want_p2 = test::fpn_p2_cpu(src, want);

  vk::GraphBuilder g(test::device(), test::kernels());
  WeightStore store;
  auto net = ResNet::load(g, store, src, spec);
  ASSERT_TRUE(net.has_value()) << net.status().message();
  std::vector<float> input(net->input_bytes() / 4);
  ops::nchw_to_c4(1, 3, spec.height, spec.width, image.data.data(), input.data());
  vk::TensorId in = g.tensor("image", input.size() * 4, vk::MemoryCategory::kState, input.data());
  std::array<vk::View, 4> outs;
  std::array<vk::TensorId, 4> out_ids;
  const auto shapes = net->output_shapes();
  for (int i = 0; i < 4; ++i) out_ids[i] = g.tensor("level", shapes[i].bytes(), vk::MemoryCategory::kState), outs[i] = out_ids[i];
  auto maps = net->record(g, in, outs);
  ASSERT_TRUE(maps.has_value()) << maps.status().message();
  auto fpn = FpnP2::load(g, store, src, *maps);
  ASSERT_TRUE(fpn.has_value()) << fpn.status().message();
  vk::TensorId p2 = g.tensor("p2", fpn->output_shape().bytes(), vk::MemoryCategory::kState);
  ASSERT_TRUE(fpn->record(g, *maps, p2).has_value());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  store.release();
  ASSERT_TRUE((*graph)->run(0).is_ok());

  for (int i = 0; i < 4; ++i) {
    const test::CpuMap& w = want[i];
    ASSERT_EQ(shapes[i].channels, w.c);
    ASSERT_EQ(shapes[i].height, w.h);
    ASSERT_EQ(shapes[i].width, w.w);
    std::vector<float> got4(shapes[i].bytes() / 4), got(w.data.size());
    ASSERT_TRUE((*graph)->download(out_ids[i], got4.data(), got4.size() * 4).is_ok());
    ops::c4_to_nchw(1, w.c, w.h, w.w, got4.data(), got.data());
    // fp32 through up to ~20 convolutions: 1e-9 NMSE against the double-accumulated reference.
    EXPECT_PARITY(got, w.data, 1e-9, 1e-3) << "level " << i;
  }
  std::vector<float> got4(fpn->output_shape().bytes() / 4), got(want_p2.data.size());
  ASSERT_TRUE((*graph)->download(p2, got4.data(), got4.size() * 4).is_ok());
  ops::c4_to_nchw(1, want_p2.c, want_p2.h, want_p2.w, got4.data(), got.data());
  EXPECT_PARITY(got, want_p2.data, 1e-9, 1e-3) << "P2";
}

// A reduced-width ResNet-50 (same structure, fewer blocks) on an odd-sized image.
TEST_F(ResNetParity, StagesAndFpnMatchCpuComposition) {
  ResNetSpec spec;
  spec.stem_channels = 4;
  spec.planes = {4, 8, 8, 12};
  spec.blocks = {2, 2, 1, 2};
  spec.height = 45;
  spec.width = 37;
  expect_stages_and_fpn_match(spec);
}

// A second stage as wide as full width's (128), whose strided 3x3 takes the gathered GEMM.
TEST_F(ResNetParity, WideStridedStageMatchesCpuComposition) {
  ResNetSpec spec;
  spec.stem_channels = 4;
  spec.planes = {4, 128, 8, 12};
  spec.blocks = {1, 1, 1, 1};
  spec.height = 29;
  spec.width = 23;
  ops::Conv2dShape s;
  s.cin = s.cout = 128;
  s.height = 8;
  s.width = 6;
  s.kernel_h = s.kernel_w = 3;
  s.stride = 2;
  s.pad_h = s.pad_w = 1;
  ASSERT_EQ(ops::conv2d_algorithm(s, {}), ops::Conv2dAlgorithm::kGatherGemm);
  expect_stages_and_fpn_match(spec);
}

TEST_F(ResNetParity, MissingOrMisShapedWeightsAreNamed) {
  ResNetSpec spec;
  spec.stem_channels = 4;
  spec.planes = {4, 4, 4, 4};
  spec.blocks = {1, 1, 1, 1};
  spec.height = spec.width = 32;
  MapTensorSource src;
  test::add_random_resnet(src, spec, 1);
  src.put("backbone.layer2.0.conv2.weight", {4, 4, 1, 1}, std::vector<float>(16, 0.f));
  vk::GraphBuilder g(test::device(), test::kernels());
  WeightStore store;
  auto net = ResNet::load(g, store, src, spec);
  ASSERT_FALSE(net.has_value());
  EXPECT_NE(std::string(net.status().message()).find("backbone.layer2.0.conv2.weight"), std::string::npos);
  MapTensorSource empty;
  EXPECT_EQ(infer_resnet_spec(empty).status().code(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace ep::nets
