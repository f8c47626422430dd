// ops/depth_pyramid against its CPU reference: conversion and bilateral filter, 2x2
// downsampling, normals, on frames smaller than the capacity (odd sizes included), with holes,
// out-of-range values and depth edges; guard words around every output.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "embodied/ops/depth_pyramid.h"
#include "support/parity.h"
#include "support/vk_fixture.h"

namespace ep::ops {
namespace {

using test::GuardedBuffer;

struct Case {
  uint32_t cap_w, cap_h, w, h, levels, radius;
};

// A slanted floor and a box in front of it (a depth edge), with speckle holes, values beyond
// the range and a few exact zeros.
std::vector<uint16_t> scene(uint32_t w, uint32_t h, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> noise(-2.0, 2.0);
  std::uniform_int_distribution<int> pick(0, 99);
  std::vector<uint16_t> d(size_t(w) * h);
  for (uint32_t v = 0; v < h; ++v) {
    for (uint32_t u = 0; u < w; ++u) {
      double mm = 1500.0 + 400.0 * double(h - v) / h + noise(rng);  // floor: farther up the image
      if (u > w / 3 && u < 2 * w / 3 && v > h / 4 && v < 3 * h / 4) mm = 900.0 + 0.5 * u + noise(rng);  // the box
      const int p = pick(rng);
      d[size_t(v) * w + u] = p < 5 ? 0 : p < 7 ? 9000 : uint16_t(std::lround(mm));
    }
  }
  return d;
}

DepthCamera camera_for(const Case& c) {
  DepthCamera cam;
  cam.width = c.w;
  cam.height = c.h;
  cam.fx = cam.fy = 0.9 * c.w;
  cam.cx = (c.w - 1) / 2.0 + 0.3;
  cam.cy = (c.h - 1) / 2.0 - 0.2;
  cam.max_depth_m = 6.0;
  return cam;
}

// The payload past the frame's `used` values still holds the sentinel: nothing was written there.
bool untouched_past(const std::vector<float>& payload, size_t used) {
  for (size_t i = used; i < payload.size(); ++i) {
    uint32_t bits;
    std::memcpy(&bits, &payload[i], 4);
    if (bits != GuardedBuffer::kSentinel) return false;
  }
  return true;
}

std::vector<float> head(std::vector<float> v, size_t n) {
  v.resize(n);
  return v;
}

class DepthPyramidParity : public test::VkTest, public ::testing::WithParamInterface<Case> {};

TEST_P(DepthPyramidParity, MatchesReference) {
  const Case c = GetParam();
  const DepthPyramidConfig cfg{c.cap_w, c.cap_h, c.levels, c.radius};
  DepthCameraBlock block;
  ASSERT_TRUE(encode_depth_camera(cfg, camera_for(c), &block).is_ok());
  std::vector<uint16_t> raw = scene(c.w, c.h, c.w * 31 + c.h);
  raw.resize(depth_raw_bytes(cfg) / 2, 0xBEEF);  // past the frame: anything

  vk::GraphBuilder g(test::device(), test::kernels());
  const auto raw_t = g.tensor("raw", depth_raw_bytes(cfg), vk::MemoryCategory::kStaging, raw.data());
  const auto cam_t = g.tensor("camera", depth_camera_bytes(), vk::MemoryCategory::kStaging, &block);
  // Buffers of the capacity's size; the frame uses their start.
  const size_t px0 = size_t(c.w) * c.h;
  auto cap_px = [&](uint32_t l) { return size_t(c.cap_w >> l) * (c.cap_h >> l); };
  auto frame_px = [&](uint32_t l) { return size_t(c.w >> l) * (c.h >> l); };
  GuardedBuffer metres(g, "metres", cap_px(0)), filtered(g, "filtered", cap_px(0));
  std::vector<GuardedBuffer> levels(c.levels), normals(c.levels);
  levels[0] = filtered;
  for (uint32_t l = 1; l < c.levels; ++l) levels[l] = GuardedBuffer(g, "level", cap_px(l));
  for (uint32_t l = 0; l < c.levels; ++l) normals[l] = GuardedBuffer(g, "normals", cap_px(l) * 4);
  Status rs = record_depth_convert(g, cfg, raw_t, cam_t, metres.view(), filtered.view());
  ASSERT_TRUE(rs.is_ok()) << rs.message();
  for (uint32_t l = 0; l + 1 < c.levels; ++l)
    ASSERT_TRUE(record_depth_downsample(g, cfg, l, cam_t, levels[l].view(), levels[l + 1].view()).is_ok());
  for (uint32_t l = 0; l < c.levels; ++l)
    ASSERT_TRUE(record_depth_normals(g, cfg, l, cam_t, levels[l].view(), normals[l].view()).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());

  std::vector<float> want_m(px0), want_f(px0);
  depth_convert_reference(block, c.radius, raw.data(), want_m.data(), want_f.data());
  // Conversion is one correctly rounded multiply and exact comparisons: bit-equal.
  const auto all_m = metres.read(**graph), all_f = filtered.read(**graph);
  EXPECT_EQ(head(all_m, px0), want_m);
  EXPECT_TRUE(untouched_past(all_m, px0));
  EXPECT_TRUE(untouched_past(all_f, px0));
  // Bilateral: GLSL exp within a few ulps of libm's, and the division: 8 ulps at 3 m, 2e-6 m.
  const auto got_f = head(all_f, px0);
  EXPECT_PARITY(got_f, want_f, 1e-12, 2e-6);
  for (size_t i = 0; i < px0; ++i) ASSERT_EQ(got_f[i] == 0.f, want_f[i] == 0.f) << "pixel " << i;

  // Each level from the device's level above (so the comparison isolates one stage).
  std::vector<float> above = got_f;
  for (uint32_t l = 0; l < c.levels; ++l) {
    const size_t px = frame_px(l);
    const auto all_level = levels[l].read(**graph);
    EXPECT_TRUE(untouched_past(all_level, px)) << "level " << l;
    const auto got_level = head(all_level, px);
    if (l > 0) {
      std::vector<float> want(px);
      depth_downsample_reference(block, l - 1, above.data(), want.data());
      EXPECT_PARITY(got_level, want, 1e-12, 2e-6) << "level " << l;
      for (size_t i = 0; i < px; ++i) ASSERT_EQ(got_level[i] == 0.f, want[i] == 0.f) << "level " << l << " pixel " << i;
    }
    std::vector<float> want_n(px * 4);
    depth_normals_reference(block, l, got_level.data(), want_n.data());
    const auto all_n = normals[l].read(**graph);
    EXPECT_TRUE(untouched_past(all_n, px * 4)) << "normals " << l;
    const auto got_n = head(all_n, px * 4);
    EXPECT_PARITY(got_n, want_n, 1e-10, 1e-5) << "normals of level " << l;
    size_t valid = 0;
    for (size_t i = 0; i < px; ++i) valid += want_n[i * 4 + 3] == 1.f;
    EXPECT_GT(valid, px / 8) << "level " << l << ": the case must have normals to compare";
    above = got_level;
  }
  EXPECT_TRUE(metres.guards_intact(**graph));
  for (uint32_t l = 0; l < c.levels; ++l) {
    EXPECT_TRUE(levels[l].guards_intact(**graph)) << "level " << l;
    EXPECT_TRUE(normals[l].guards_intact(**graph)) << "normals " << l;
  }
}

INSTANTIATE_TEST_SUITE_P(Ops, DepthPyramidParity,
                         ::testing::Values(Case{64, 48, 64, 48, 3, 2}, Case{80, 60, 37, 29, 3, 1},
                                           Case{160, 120, 160, 120, 4, 3}, Case{96, 64, 90, 61, 2, 0}));

TEST(DepthPyramid, RefusesBadCameras) {
  const DepthPyramidConfig cfg{64, 48, 3, 2};
  DepthCameraBlock b;
  DepthCamera cam = camera_for({64, 48, 64, 48, 3, 2});
  EXPECT_TRUE(encode_depth_camera(cfg, cam, &b).is_ok());
  DepthCamera big = cam;
  big.width = 65;
  EXPECT_FALSE(encode_depth_camera(cfg, big, &b).is_ok());
  DepthCamera small = cam;
  small.width = 15;  // 15 >> 2 = 3 pixels at the last level
  EXPECT_FALSE(encode_depth_camera(cfg, small, &b).is_ok());
  DepthCamera nan = cam;
  nan.fx = NAN;
  EXPECT_FALSE(encode_depth_camera(cfg, nan, &b).is_ok());
  DepthCamera range = cam;
  range.min_depth_m = 7;
  EXPECT_FALSE(encode_depth_camera(cfg, range, &b).is_ok());
  EXPECT_FALSE(check_depth_pyramid_config({64, 48, 5, 2}).is_ok());
  EXPECT_FALSE(check_depth_pyramid_config({64, 48, 3, 5}).is_ok());
}

}  // namespace
}  // namespace ep::ops
