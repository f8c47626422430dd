// The whole occupancy predictor over many frames at micro widths (make_occupancy_micro.py), on
// generated RGB-D views of a room-sized scene:
//   - continuous mode, a 3-view image window, 104 frames after start-up: no project heap
//     allocation and no Vulkan object or memory creation (the context is sealed);
//   - the incremental image volume (one view added, the oldest subtracted) answers as the
//     volume recomputed from the window's views does, through several wrap-arounds.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "embodied/core/alloc_stats.h"
#include "embodied/model/model_file.h"
#include "embodied/perception/occupancy.h"
#include "embodied/vk/context.h"
#include "embodied/vk/kernel_cache.h"

namespace ep {
namespace {

namespace fs = std::filesystem;
constexpr uint32_t kW = 64, kH = 48;

// A view of a box room from inside: colour from the ray direction, depth to the nearest wall,
// the camera turning about the vertical and moving a little from view to view.
struct View {
  std::vector<uint8_t> bgr;
  std::vector<uint16_t> depth;
  perception::FrameInput frame;
};

View make_view(int i) {
  View v;
  v.bgr.resize(size_t(kW) * kH * 3);
  v.depth.resize(size_t(kW) * kH);
  const double yaw = 0.45 * i, cx = 0.15 * std::sin(0.7 * i), cy = 0.1 * std::cos(0.5 * i), cz = 0.6;
  const double fx = 52, fy = 52, px = kW / 2.0, py = kH / 2.0;
  // OpenCV camera (x right, y down, z forward) -> world (z up): forward = (cos, sin, 0).
  const double c = std::cos(yaw), s = std::sin(yaw);
  const double R[3][3] = {{s, 0, c}, {-c, 0, s}, {0, -1, 0}};  // columns: cam x, y, z in world
  for (uint32_t y = 0; y < kH; ++y) {
    for (uint32_t x = 0; x < kW; ++x) {
      const double dc[3] = {(x - px) / fx, (y - py) / fy, 1.0};
      double dw[3];
      for (int r = 0; r < 3; ++r) dw[r] = R[r][0] * dc[0] + R[r][1] * dc[1] + R[r][2] * dc[2];
      // Walls at |x| = 2.8, |y| = 2.6, floor at z = -0.4, ceiling at z = 1.6.
      double t = 1e9;
      const double o[3] = {cx, cy, cz}, lo[3] = {-2.8, -2.6, -0.4}, hi[3] = {2.8, 2.6, 1.6};
      for (int a = 0; a < 3; ++a) {
        if (dw[a] > 1e-9) t = std::min(t, (hi[a] - o[a]) / dw[a]);
        if (dw[a] < -1e-9) t = std::min(t, (lo[a] - o[a]) / dw[a]);
      }
      const size_t p = size_t(y) * kW + x;
      v.depth[p] = (x + y + i) % 17 == 0 ? 0 : uint16_t(std::lround(t * 1000.0));  // z depth = t (dc.z = 1)
      for (int ch = 0; ch < 3; ++ch) {
        const double hit = o[ch] + t * dw[ch];
        v.bgr[p * 3 + ch] = uint8_t(128 + 120 * std::sin(3.0 * hit + ch));
      }
    }
  }
  perception::FrameInput& f = v.frame;
  f.bgr = v.bgr.data();
  f.width = kW;
  f.height = kH;
  f.stride = size_t(kW) * 3;
  f.depth = v.depth.data();
  f.depth_width = kW;
  f.depth_height = kH;
  f.depth_shift = 1000;
  f.cam2img = {fx, 0, px, 0, 0, fy, py, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  f.depth_cam2img = f.cam2img;
  f.cam2global = {R[0][0], R[0][1], R[0][2], cx, R[1][0], R[1][1], R[1][2], cy,
                  R[2][0], R[2][1], R[2][2], cz, 0, 0, 0, 1};
  return v;
}

class OccupancyFrames : public ::testing::Test {
 protected:
  void SetUp() override {
    const char* d = std::getenv("EP_OCC_MICRO_DIR");
    const std::string path = std::string(d ? d : "") + "/micro_occ.epm";
    if (!d || !fs::exists(path)) GTEST_SKIP() << "no micro occupancy model";
    auto m = model::ModelFile::open(path);
    ASSERT_TRUE(m.has_value()) << m.status().message();
    model_ = std::make_unique<model::ModelFile>(std::move(m).value());
    for (int i = 0; i < kDistinct; ++i) views_.push_back(make_view(i));
  }
  perception::OccupancyCapacities capacities() const {
    perception::OccupancyCapacities cap;
    cap.window_views = 3;
    cap.image_width = cap.depth_width = kW;
    cap.image_height = cap.depth_height = kH;
    cap.points_per_frame = kW * kH;
    cap.voxels = 6000;  // fills after a few frames: the overflow path is in the loop too
    return cap;
  }
  static constexpr int kDistinct = 7;
  std::unique_ptr<model::ModelFile> model_;
  std::vector<View> views_;
};

TEST_F(OccupancyFrames, ContinuousFramesAfterStartUpAllocateNothing) {
  if (!alloc::hooks_installed()) GTEST_SKIP() << "allocation hooks not linked";
  alloc::register_project_thread();
  auto ctx = vk::Context::create(vk::options_from_environment());
  ASSERT_TRUE(ctx.has_value()) << ctx.status().message();
  auto kernels = vk::KernelCache::create(**ctx);
  ASSERT_TRUE(kernels.has_value());
  auto occ = perception::OccupancyPredictor::create(**ctx, **kernels, *model_, perception::OccupancyMode::kContinuous,
                                                    capacities(), {});
  ASSERT_TRUE(occ.has_value()) << occ.status().message();
  // Start-up: one frame before sealing (first-use paths: pipelines, descriptor sets).
  perception::FrameInput f = views_[0].frame;
  ASSERT_TRUE((*occ)->push_frame(f).is_ok());
  (*ctx)->seal();
  const alloc::Counts before = alloc::snapshot();
  const vk::CreationCounts created_before = (*ctx)->creation_counts();
  constexpr int kRounds = 104;
  int failures = 0, wrong = 0;
  uint64_t occupied = 0;
  for (int round = 1; round <= kRounds; ++round) {
    f = views_[round % kDistinct].frame;
    f.index = round;
    f.timestamp = 0.1 * round;
    f.has_timestamp = true;
    failures += !(*occ)->push_frame(f).is_ok();
    const perception::OccupancyResult& a = (*occ)->answer();
    wrong += a.frame != round || a.labels.size() != 40u * 40 * 16;
    occupied += a.occupied;
  }
  const alloc::Counts used = alloc::difference(alloc::snapshot(), before);
  const vk::CreationCounts created_after = (*ctx)->creation_counts();
  (*ctx)->unseal_for_teardown();
  EXPECT_EQ(failures, 0);
  EXPECT_EQ(wrong, 0);
  EXPECT_GT(occupied, 0u);
  EXPECT_EQ((*occ)->counters().frames, uint64_t(kRounds) + 1);
  EXPECT_GT((*occ)->counters().voxel_overflow, 0u) << "the voxel set was meant to fill";
  EXPECT_EQ(used.project_new, 0u) << "operator new on a project thread after start-up";
  EXPECT_EQ(used.project_malloc, 0u) << "malloc on a project thread after start-up";
  EXPECT_EQ(created_after.objects, created_before.objects);
  EXPECT_EQ(created_after.allocations, created_before.allocations);
  EXPECT_EQ(created_after.refused, created_before.refused);
  std::printf("%d frames: driver allocations per frame %.2f (reported, not asserted)\n", kRounds,
              double(used.driver) / kRounds);
}

TEST_F(OccupancyFrames, IncrementalVolumeAnswersAsRecomputedOverWrapArounds) {
  auto ctx = vk::Context::create(vk::options_from_environment());
  ASSERT_TRUE(ctx.has_value()) << ctx.status().message();
  auto kernels = vk::KernelCache::create(**ctx);
  ASSERT_TRUE(kernels.has_value());
  perception::OccupancyOptions recompute, incremental;
  recompute.recompute_image_volume = true;
  auto a = perception::OccupancyPredictor::create(**ctx, **kernels, *model_, perception::OccupancyMode::kContinuous,
                                                  capacities(), incremental);
  ASSERT_TRUE(a.has_value()) << a.status().message();
  auto b = perception::OccupancyPredictor::create(**ctx, **kernels, *model_, perception::OccupancyMode::kContinuous,
                                                  capacities(), recompute);
  ASSERT_TRUE(b.has_value()) << b.status().message();
  const uint64_t cells = 40u * 40 * 16;
  for (int i = 0; i < 10; ++i) {  // window 3: views leave at frames 3..9
    perception::FrameInput f = views_[i % kDistinct].frame;
    f.index = i;
    ASSERT_TRUE((*a)->push_frame(f).is_ok());
    ASSERT_TRUE((*b)->push_frame(f).is_ok());
    const auto& la = (*a)->answer().labels;
    const auto& lb = (*b)->answer().labels;
    ASSERT_EQ(la.size(), cells);
    ASSERT_EQ(lb.size(), cells);
    uint64_t same = 0;
    for (uint64_t c = 0; c < cells; ++c) same += la[c] == lb[c];
    // Sums in another order (add then subtract against a fresh sum): near-ties may flip.
    EXPECT_GE(double(same) / cells, 0.999) << "frame " << i;
  }
}

}  // namespace
}  // namespace ep
