// ops/tsdf_volume against its CPU reference over a sequence of frames: the claimed slots and
// tags, the volume's every voxel (bit-equal), the lost-claim count, and the raycast model depth,
// including a move far enough that blocks take over the slots of others (the rolling volume).
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <vector>

#include "embodied/ops/depth_pyramid.h"
#include "embodied/ops/tsdf_volume.h"
#include "ops/odometry_scene.h"
#include "support/parity.h"
#include "support/vk_fixture.h"

namespace ep::ops {
namespace {

using test::GuardedBuffer;

Eigen::Isometry3f pose(float yaw_deg, float pitch_deg, Eigen::Vector3f t) {
  Eigen::Isometry3f p = Eigen::Isometry3f::Identity();
  p.linear() = (Eigen::AngleAxisf(yaw_deg * float(M_PI) / 180, Eigen::Vector3f::UnitY()) *
                Eigen::AngleAxisf(pitch_deg * float(M_PI) / 180, Eigen::Vector3f::UnitX()))
                   .toRotationMatrix();
  p.translation() = t;
  return p;
}

struct Case {
  uint32_t cap_w, cap_h, w, h;
  uint32_t blocks;
  double voxel_m;
  uint32_t stride;
};

class TsdfVolumeParity : public test::VkTest, public ::testing::WithParamInterface<Case> {};

TEST_P(TsdfVolumeParity, SequenceMatchesReference) {
  const Case c = GetParam();
  const DepthPyramidConfig dcfg{c.cap_w, c.cap_h, 2, 0};
  const TsdfConfig tcfg{c.blocks, c.voxel_m, c.stride, 4};
  DepthCamera cam;
  cam.width = c.w;
  cam.height = c.h;
  cam.fx = cam.fy = 0.9 * c.w;
  cam.cx = (c.w - 1) / 2.0;
  cam.cy = (c.h - 1) / 2.0;
  DepthCameraBlock cb;
  ASSERT_TRUE(encode_depth_camera(dcfg, cam, &cb).is_ok());

  vk::GraphBuilder g(test::device(), test::kernels());
  const auto cam_t = g.tensor("camera", depth_camera_bytes(), vk::MemoryCategory::kStaging, &cb);
  const auto frame_t = g.tensor("frame", tsdf_frame_bytes(), vk::MemoryCategory::kStaging);
  const auto metres_t = g.tensor("metres", depth_level_bytes(dcfg, 0), vk::MemoryCategory::kStaging);
  const auto voxels_t = g.tensor("voxels", tsdf_voxel_bytes(tcfg), vk::MemoryCategory::kState);
  const auto tags_t = g.tensor("tags", tsdf_tag_bytes(tcfg), vk::MemoryCategory::kState);
  const auto list_t = g.tensor("list", tsdf_list_bytes(tcfg), vk::MemoryCategory::kState);
  const auto counts_t = g.tensor("counts", kTsdfCountsBytes, vk::MemoryCategory::kState);
  const auto seed1_t = g.tensor("seed1", depth_level_bytes(dcfg, 1), vk::MemoryCategory::kStaging);
  GuardedBuffer model(g, "model", depth_level_bytes(dcfg, 0) / 4), model1(g, "model1", depth_level_bytes(dcfg, 1) / 4);
  g.fill(counts_t, 0, kTsdfCountsBytes, 0);
  ASSERT_TRUE(record_tsdf_integrate(g, tcfg, dcfg, cam_t, frame_t, metres_t, voxels_t, tags_t, list_t, counts_t).is_ok());
  ASSERT_TRUE(record_tsdf_raycast(g, tcfg, dcfg, 0, cam_t, frame_t, metres_t, voxels_t, tags_t, model.view()).is_ok());
  ASSERT_TRUE(record_tsdf_raycast(g, tcfg, dcfg, 1, cam_t, frame_t, seed1_t, voxels_t, tags_t, model1.view()).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();

  std::vector<uint32_t> voxels(tsdf_voxel_bytes(tcfg) / 4, 0), got_voxels(voxels.size());
  std::vector<int32_t> tags(tsdf_tag_bytes(tcfg) / 4, 0), got_tags(tags.size());
  // Small steps, then a 5 m move (other blocks take the slots of the first ones), then back.
  const Eigen::Isometry3f poses[] = {pose(0, 0, {0, 0, 0}),      pose(2, -1, {0.03f, 0.01f, 0.02f}),
                                     pose(4, -2, {0.06f, 0.0f, 0.05f}), pose(-10, 5, {5.0f, 0.2f, -1.0f}),
                                     pose(1, 0, {0.02f, 0, 0})};
  size_t reused = 0, valid_model = 0;
  for (uint32_t k = 0; k < 5; ++k) {
    std::vector<float> metres = scene::corner_view(c.w, c.h, float(cam.fx), poses[k], 10 + k);
    metres.resize(depth_level_bytes(dcfg, 0) / 4, 55.f);  // past the frame: garbage
    TsdfFrame f;
    const Eigen::Matrix4f m = poses[k].matrix();
    for (int r = 0; r < 3; ++r)
      for (int q = 0; q < 4; ++q) f.camera_to_world[r * 4 + q] = m(r, q);
    f.trunc_m = 2.5 * c.voxel_m;
    f.max_depth_m = 4.0;
    f.max_weight = 3;  // reached within the sequence: the cap is exercised
    f.frame = k + 1;
    TsdfFrameBlock fb;
    ASSERT_TRUE(encode_tsdf_frame(tcfg, cb, f, &fb).is_ok());
    ASSERT_TRUE((*graph)->write(frame_t, &fb, sizeof(fb)).is_ok());
    ASSERT_TRUE((*graph)->write(metres_t, metres.data(), metres.size() * 4).is_ok());
    std::vector<float> seed1(depth_level_bytes(dcfg, 1) / 4, 0.f);
    depth_downsample_reference(cb, 0, metres.data(), seed1.data());
    ASSERT_TRUE((*graph)->write(seed1_t, seed1.data(), seed1.size() * 4).is_ok());
    ASSERT_TRUE((*graph)->run(0).is_ok());

    std::vector<uint32_t> listed;
    uint32_t lost = 0;
    const std::vector<int32_t> tags_before = tags;
    tsdf_integrate_reference(tcfg, cb, fb, metres.data(), voxels.data(), tags.data(), &listed, &lost);
    uint32_t counts[8];
    ASSERT_TRUE((*graph)->download(counts_t, counts, sizeof(counts)).is_ok());
    ASSERT_EQ(counts[0], listed.size()) << "frame " << k;
    EXPECT_EQ(counts[1], lost) << "frame " << k;
    std::vector<uint32_t> got_list(listed.size());
    ASSERT_TRUE((*graph)->download(list_t, got_list.data(), got_list.size() * 4).is_ok());
    std::sort(listed.begin(), listed.end());
    std::sort(got_list.begin(), got_list.end());
    EXPECT_EQ(got_list, listed) << "frame " << k;
    for (uint32_t e : listed) reused += (e >> 31) && tags_before[(e & 0x7FFFFFFFu) * 4 + 3] != 0;
    ASSERT_TRUE((*graph)->download(tags_t, got_tags.data(), got_tags.size() * 4).is_ok());
    EXPECT_EQ(got_tags, tags) << "frame " << k;
    ASSERT_TRUE((*graph)->download(voxels_t, got_voxels.data(), got_voxels.size() * 4).is_ok());
    size_t differ = 0;
    for (size_t i = 0; i < voxels.size(); ++i) differ += got_voxels[i] != voxels[i];
    EXPECT_EQ(differ, 0u) << "frame " << k << ": voxels differ";

    for (uint32_t level = 0; level < 2; ++level) {
      std::vector<float> want(metres.size(), 0.f);
      tsdf_raycast_reference(tcfg, cb, fb, level, level ? seed1.data() : metres.data(), voxels.data(), tags.data(),
                             want.data());
      const auto got_all = (level ? model1 : model).read(**graph);
      const size_t px = size_t(c.w >> level) * (c.h >> level);
      const std::vector<float> got(got_all.begin(), got_all.begin() + px), want_px(want.begin(), want.begin() + px);
      for (size_t i = 0; i < px; ++i)
        ASSERT_EQ(got[i] == 0.f, want_px[i] == 0.f) << "frame " << k << " level " << level << " pixel " << i;
      // The crossing's interpolation divides: 1e-6 m.
      EXPECT_PARITY(got, want_px, 1e-12, 1e-6) << "frame " << k << " level " << level;
      for (size_t i = 0; i < px; ++i) valid_model += want_px[i] > 0.f;
      EXPECT_TRUE((level ? model1 : model).guards_intact(**graph));
    }
  }
  EXPECT_GT(valid_model, size_t(c.w) * c.h) << "the raycast must find surfaces to compare";
  EXPECT_GT(reused, 0u) << "the sequence must move blocks into slots other blocks held";
}

INSTANTIATE_TEST_SUITE_P(Ops, TsdfVolumeParity,
                         ::testing::Values(Case{64, 48, 64, 48, 16, 0.04, 2}, Case{100, 80, 97, 71, 8, 0.08, 1},
                                           Case{160, 120, 160, 120, 32, 0.02, 3}));

// A volume smaller than the view: blocks of one frame compete for slots. Which one wins is up
// to the device's scheduling, but every slot named is listed once, and the losers are counted.
class TsdfVolumeOverflow : public test::VkTest {};

TEST_F(TsdfVolumeOverflow, CountsLostClaims) {
  const DepthPyramidConfig dcfg{64, 48, 2, 0};
  const TsdfConfig tcfg{2, 0.04, 1, 4};  // 0.64 m across
  DepthCamera cam;
  cam.width = 64;
  cam.height = 48;
  cam.fx = cam.fy = 58;
  cam.cx = 31.5;
  cam.cy = 23.5;
  DepthCameraBlock cb;
  ASSERT_TRUE(encode_depth_camera(dcfg, cam, &cb).is_ok());
  vk::GraphBuilder g(test::device(), test::kernels());
  const auto cam_t = g.tensor("camera", depth_camera_bytes(), vk::MemoryCategory::kStaging, &cb);
  TsdfFrame f;
  TsdfFrameBlock fb;
  ASSERT_TRUE(encode_tsdf_frame(tcfg, cb, f, &fb).is_ok());
  const auto frame_t = g.tensor("frame", tsdf_frame_bytes(), vk::MemoryCategory::kStaging, &fb);
  std::vector<float> metres = scene::corner_view(64, 48, 58, Eigen::Isometry3f::Identity(), 3);
  const auto metres_t = g.tensor("metres", depth_level_bytes(dcfg, 0), vk::MemoryCategory::kStaging, metres.data());
  const auto voxels_t = g.tensor("voxels", tsdf_voxel_bytes(tcfg), vk::MemoryCategory::kState);
  const auto tags_t = g.tensor("tags", tsdf_tag_bytes(tcfg), vk::MemoryCategory::kState);
  const auto list_t = g.tensor("list", tsdf_list_bytes(tcfg), vk::MemoryCategory::kState);
  const auto counts_t = g.tensor("counts", kTsdfCountsBytes, vk::MemoryCategory::kState);
  g.fill(counts_t, 0, kTsdfCountsBytes, 0);
  ASSERT_TRUE(record_tsdf_integrate(g, tcfg, dcfg, cam_t, frame_t, metres_t, voxels_t, tags_t, list_t, counts_t).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());
  std::vector<uint32_t> voxels(tsdf_voxel_bytes(tcfg) / 4, 0), listed;
  std::vector<int32_t> tags(tsdf_tag_bytes(tcfg) / 4, 0);
  uint32_t lost = 0;
  tsdf_integrate_reference(tcfg, cb, fb, metres.data(), voxels.data(), tags.data(), &listed, &lost);
  uint32_t counts[8];
  ASSERT_TRUE((*graph)->download(counts_t, counts, sizeof(counts)).is_ok());
  ASSERT_EQ(counts[0], listed.size());
  std::vector<uint32_t> got(listed.size());
  ASSERT_TRUE((*graph)->download(list_t, got.data(), got.size() * 4).is_ok());
  for (uint32_t& e : got) e &= 0x7FFFFFFFu;
  for (uint32_t& e : listed) e &= 0x7FFFFFFFu;
  std::sort(got.begin(), got.end());
  std::sort(listed.begin(), listed.end());
  EXPECT_EQ(got, listed) << "every slot named, listed once";
  EXPECT_GT(lost, 0u) << "the case must overflow";
  EXPECT_GT(counts[1], 0u);
  // Each of the 8 slots keeps one winner; every other named sample is lost.
  EXPECT_LE(counts[1], 3u * 64 * 48);
}

TEST(TsdfVolume, RefusesBadFrames) {
  const TsdfConfig c;
  DepthCameraBlock cb{};
  cb.fx = cb.fy = 500;
  TsdfFrame f;
  TsdfFrameBlock b;
  EXPECT_TRUE(encode_tsdf_frame(c, cb, f, &b).is_ok());
  f.frame = 0;
  EXPECT_FALSE(encode_tsdf_frame(c, cb, f, &b).is_ok());
  f = TsdfFrame{};
  f.max_weight = kTsdfMaxWeight + 1;
  EXPECT_FALSE(encode_tsdf_frame(c, cb, f, &b).is_ok());
  f = TsdfFrame{};
  f.camera_to_world[7] = INFINITY;
  EXPECT_FALSE(encode_tsdf_frame(c, cb, f, &b).is_ok());
  EXPECT_FALSE(check_tsdf_config({1, 0.02, 2, 4}).is_ok());
  EXPECT_FALSE(check_tsdf_config({32, 0.0, 2, 4}).is_ok());
  EXPECT_FALSE(check_tsdf_config({24, 0.02, 2, 4}).is_ok());
}

}  // namespace
}  // namespace ep::ops
