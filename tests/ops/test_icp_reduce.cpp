// ops/icp_reduce against its CPU reference: the associations and gates bit-equal (inlier and
// source counts), the sums within float32 accumulation error, on frames smaller than the
// capacity, every level, poses near and far from the truth.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <random>
#include <vector>

#include "embodied/ops/depth_pyramid.h"
#include "embodied/ops/icp_reduce.h"
#include "ops/odometry_scene.h"
#include "support/parity.h"
#include "support/vk_fixture.h"

namespace ep::ops {
namespace {

using test::GuardedBuffer;

using scene::corner_view;

struct Case {
  uint32_t cap_w, cap_h, w, h;
  double angle_deg, shift_m;  // the step's pose error
};

class IcpReduceParity : public test::VkTest, public ::testing::WithParamInterface<Case> {};

TEST_P(IcpReduceParity, MatchesReference) {
  const Case c = GetParam();
  const DepthPyramidConfig cfg{c.cap_w, c.cap_h, 3, 2};
  DepthCamera cam;
  cam.width = c.w;
  cam.height = c.h;
  cam.fx = cam.fy = 0.9 * c.w;
  cam.cx = (c.w - 1) / 2.0;
  cam.cy = (c.h - 1) / 2.0;
  DepthCameraBlock block;
  ASSERT_TRUE(encode_depth_camera(cfg, cam, &block).is_ok());
  // Model: the view from the origin; source: from a camera 2 cm and 1 degree away.
  Eigen::Isometry3f truth = Eigen::Isometry3f::Identity();
  truth.linear() = Eigen::AngleAxisf(0.0175f, Eigen::Vector3f(0.3f, 1, 0.2f).normalized()).toRotationMatrix();
  truth.translation() = Eigen::Vector3f(0.02f, -0.01f, 0.015f);
  const float f = float(cam.fx);
  std::vector<float> model0 = corner_view(c.w, c.h, f, Eigen::Isometry3f::Identity(), 1);
  std::vector<float> source0 = corner_view(c.w, c.h, f, truth, 2);
  // Pyramids and normals by the references.
  std::vector<std::vector<float>> md(3), sd(3), mn(3), sn(3);
  md[0] = model0;
  sd[0] = source0;
  for (uint32_t l = 0; l < 3; ++l) {
    const size_t px = size_t(c.w >> l) * (c.h >> l);
    if (l > 0) {
      md[l].resize(px);
      sd[l].resize(px);
      depth_downsample_reference(block, l - 1, md[l - 1].data(), md[l].data());
      depth_downsample_reference(block, l - 1, sd[l - 1].data(), sd[l].data());
    }
    mn[l].resize(px * 4);
    sn[l].resize(px * 4);
    depth_normals_reference(block, l, md[l].data(), mn[l].data());
    depth_normals_reference(block, l, sd[l].data(), sn[l].data());
  }
  // The step's pose: the truth perturbed.
  Eigen::Isometry3d guess = truth.cast<double>();
  guess.rotate(Eigen::AngleAxisd(c.angle_deg * M_PI / 180, Eigen::Vector3d(1, -0.5, 0.25).normalized()));
  guess.translation() += Eigen::Vector3d(c.shift_m, -0.5 * c.shift_m, 0.3 * c.shift_m);
  IcpStep step;
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 4; ++k) step.source_to_model[r * 4 + k] = guess.matrix()(r, k);
  IcpStepBlock sb;
  ASSERT_TRUE(encode_icp_step(block, step, &sb).is_ok());

  vk::GraphBuilder g(test::device(), test::kernels());
  const auto cam_t = g.tensor("camera", depth_camera_bytes(), vk::MemoryCategory::kStaging, &block);
  const auto step_t = g.tensor("step", icp_step_bytes(), vk::MemoryCategory::kStaging, &sb);
  std::vector<std::vector<float>> pad(12);
  std::vector<vk::TensorId> ts;
  for (uint32_t l = 0; l < 3; ++l) {
    // Capacity-sized inputs, the frame at their start, garbage past it.
    auto put = [&](const std::vector<float>& v, uint64_t bytes) {
      pad[ts.size()] = v;
      pad[ts.size()].resize(bytes / 4, 777.f);
      ts.push_back(g.tensor("in", bytes, vk::MemoryCategory::kState, pad[ts.size()].data()));
    };
    put(sd[l], depth_level_bytes(cfg, l));
    put(sn[l], depth_normal_bytes(cfg, l));
    put(md[l], depth_level_bytes(cfg, l));
    put(mn[l], depth_normal_bytes(cfg, l));
  }
  // Each level against the model's same level, and levels 0 and 1 against the model a level up.
  const std::pair<uint32_t, uint32_t> pairs[] = {{0, 0}, {1, 1}, {2, 2}, {0, 1}, {1, 2}};
  std::vector<GuardedBuffer> partials;
  for (const auto& [l, ml] : pairs) {
    partials.emplace_back(g, "partials", icp_partial_bytes(c.cap_h >> l) / 4);
    ASSERT_TRUE(record_icp_reduce(g, cfg, l, ml, cam_t, step_t, ts[4 * l], ts[4 * l + 1], ts[4 * ml + 2],
                                  ts[4 * ml + 3], partials.back().view())
                    .is_ok());
  }
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());
  for (size_t pi = 0; pi < 5; ++pi) {
    const auto [l, ml] = pairs[pi];
    const auto want = icp_reduce_reference(block, sb, l, ml, sd[l].data(), sn[l].data(), md[ml].data(), mn[ml].data());
    const auto rows = partials[pi].read(**graph);
    std::array<double, kIcpSums> got{};
    size_t non_finite = 0;
    for (size_t i = 0; i < rows.size(); ++i) {
      non_finite += !std::isfinite(rows[i]);
      got[i % kIcpSums] += rows[i];
    }
    EXPECT_EQ(non_finite, 0u);
    EXPECT_TRUE(partials[pi].guards_intact(**graph)) << "level " << l;
    // Counts: the same decisions.
    EXPECT_EQ(got[kIcpValidSource], want[kIcpValidSource]) << "level " << l;
    EXPECT_EQ(got[kIcpInliers], want[kIcpInliers]) << "level " << l;
    EXPECT_GT(want[kIcpInliers], want[kIcpValidSource] * 0.2) << "level " << l << ": the case must associate";
    // Sums: float32 accumulation of up to ~30 000 terms: 1e-5 of the largest of their kind.
    double hmax = 0, gmax = 0;
    for (int k = 0; k < 21; ++k) hmax = std::max(hmax, std::abs(want[kIcpHessian + k]));
    for (int k = 0; k < 6; ++k) gmax = std::max(gmax, std::abs(want[kIcpGradient + k]));
    for (int k = 0; k < 21; ++k) EXPECT_NEAR(got[kIcpHessian + k], want[kIcpHessian + k], 1e-5 * hmax) << "H " << k;
    for (int k = 0; k < 6; ++k) EXPECT_NEAR(got[kIcpGradient + k], want[kIcpGradient + k], 1e-5 * gmax) << "g " << k;
    EXPECT_NEAR(got[kIcpWeightedSquares], want[kIcpWeightedSquares], 1e-5 * want[kIcpWeightedSquares]);
    EXPECT_NEAR(got[kIcpSquares], want[kIcpSquares], 1e-5 * want[kIcpSquares]);
    EXPECT_EQ(got[31], 0.0);
  }
}

INSTANTIATE_TEST_SUITE_P(Ops, IcpReduceParity,
                         ::testing::Values(Case{64, 48, 64, 48, 0.0, 0.0}, Case{160, 120, 150, 111, 1.0, 0.01},
                                           Case{320, 240, 320, 240, 3.0, 0.03}, Case{96, 80, 91, 77, 0.5, 0.05}));

TEST(IcpReduce, RefusesBadSteps) {
  DepthCameraBlock b{};
  b.fx = b.fy = 500;
  IcpStepBlock out;
  IcpStep s;
  EXPECT_TRUE(encode_icp_step(b, s, &out).is_ok());
  s.source_to_model[3] = NAN;
  EXPECT_FALSE(encode_icp_step(b, s, &out).is_ok());
  s = IcpStep{};
  s.huber_m = 0;
  EXPECT_FALSE(encode_icp_step(b, s, &out).is_ok());
  s = IcpStep{};
  s.min_normal_cos = 2;
  EXPECT_FALSE(encode_icp_step(b, s, &out).is_ok());
}

}  // namespace
}  // namespace ep::ops
