// The synthetic room: deterministic, fast, geometrically consistent (depth unprojected with
// the frame's own pose and axis alignment lands on the room's surfaces), allocation-free.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <chrono>
#include <algorithm>
#include <cstring>
#include <ctime>
#include <vector>

#include "embodied/core/alloc_stats.h"
#include "embodied/drivers/pose/pose_validation.h"
#include "embodied/drivers/source_factory.h"
#include "embodied/drivers/synthetic/room_scene.h"
#include "embodied/drivers/synthetic/synthetic_source.h"

namespace ep::drivers {
namespace {

constexpr std::chrono::milliseconds kNoWait{0};

std::unique_ptr<FrameSource> open_synthetic(const std::string& uri, const SourceOptions& o = {}) {
  auto s = make_frame_source(uri, o);
  EXPECT_TRUE(s.has_value()) << s.status().message();
  if (!s.has_value()) return nullptr;
  EXPECT_TRUE((*s)->open(FrameCapacities{}).is_ok());
  return std::move(*s);
}

TEST(Synthetic, HundredFramesByDefaultAndMaxFramesLimits) {
  auto s = open_synthetic("synthetic:");
  EXPECT_EQ(s->info().frame_count, 100);
  EXPECT_EQ(s->info().colour_width, 640u);
  EXPECT_EQ(s->info().depth_height, 480u);
  EXPECT_FALSE(s->info().live);
  SourceOptions o;
  o.max_frames = 7;
  auto limited = open_synthetic("synthetic:", o);
  EXPECT_EQ(limited->info().frame_count, 7);
  auto frame = Frame::allocate(limited->info().capacities());
  int n = 0;
  while (limited->next(*frame, kNoWait).is_ok()) ++n;
  EXPECT_EQ(n, 7);
}

TEST(Synthetic, DeterministicAndFast) {
  auto a = open_synthetic("synthetic:?frames=10");
  auto b = open_synthetic("synthetic:?frames=10");
  auto fa = Frame::allocate(a->info().capacities());
  auto fb = Frame::allocate(b->info().capacities());
  alloc::register_project_thread();
  // Thread CPU time, so other processes on a shared machine do not count against the renderer.
  auto cpu_ms = [] {
    timespec t;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
  };
  std::vector<double> ms;
  ms.reserve(10);
  alloc::Counts before = alloc::snapshot();
  for (int i = 0; i < 10; ++i) {
    const double t0 = cpu_ms();
    ASSERT_TRUE(a->next(*fa, kNoWait).is_ok());
    ms.push_back(cpu_ms() - t0);
    ASSERT_TRUE(b->next(*fb, kNoWait).is_ok());
    ASSERT_EQ(std::memcmp(fa->colour(), fb->colour(), 640 * 480 * 3), 0);
    ASSERT_EQ(std::memcmp(fa->depth(), fb->depth(), 640 * 480 * 2), 0);
    ASSERT_EQ(fa->cam2global, fb->cam2global);
  }
  const alloc::Counts used = alloc::difference(alloc::snapshot(), before);
  if (alloc::hooks_installed()) {
    EXPECT_EQ(used.project(), 0u);
  }
  std::sort(ms.begin(), ms.end());
  std::printf("synthetic 640x480: median %.1f ms, slowest %.1f ms of CPU per frame (10 frames)\n", ms[5], ms[9]);
  EXPECT_LT(ms[5], 100.0);
}

TEST(Synthetic, DepthUnprojectsOntoTheRoomInTheAlignedFrame) {
  auto s = open_synthetic("synthetic:?frames=20");
  auto f = Frame::allocate(s->info().capacities());
  const auto& room = synthetic::default_room();
  for (int i = 0; i < 20; ++i) {
    ASSERT_TRUE(s->next(*f, kNoWait).is_ok());
    ASSERT_EQ(f->pose, PoseState::kMeasured);
    ASSERT_TRUE(validate_pose(f->cam2global, "synthetic").is_ok());
    const Eigen::Matrix4d a_t = f->axis_align * f->cam2global;
    const Eigen::Matrix3d k_inv = f->depth_cam2img.topLeftCorner<3, 3>().inverse();
    int valid = 0, on_floor = 0;
    double min_z = 1e9;
    for (uint32_t v = 0; v < 480; v += 16) {
      for (uint32_t u = 0; u < 640; u += 16) {
        const uint16_t raw = f->depth()[v * 640 + u];
        if (!raw) continue;
        ++valid;
        const double d = raw / double(f->depth_shift);
        const Eigen::Vector3d pc = k_inv * Eigen::Vector3d(u * d, v * d, d);
        const Eigen::Vector3d p = (a_t * pc.homogeneous()).head<3>();
        // Every point lies inside the room (within the mm quantisation).
        for (int k = 0; k < 3; ++k) {
          ASSERT_GE(p[k], room.room_min[k] - 0.01) << i << " " << u << "," << v;
          ASSERT_LE(p[k], room.room_max[k] + 0.01);
        }
        min_z = std::min(min_z, p.z());
        on_floor += std::abs(p.z()) < 0.01;
      }
    }
    EXPECT_GT(valid, 1000);
    EXPECT_GT(on_floor, 10) << "frame " << i << " sees the floor at z = 0";
    EXPECT_NEAR(min_z, 0.0, 0.01);
  }
}

TEST(Synthetic, LiveModePacesFramesOnTheClock) {
  auto s = open_synthetic("synthetic:?frames=4&width=64&height=48&live=1&fps=50");
  EXPECT_TRUE(s->info().live);
  auto f = Frame::allocate(s->info().capacities());
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < 4; ++i) ASSERT_TRUE(s->next(*f, std::chrono::milliseconds(500)).is_ok());
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GE(ms, 55.0);  // frames at 0, 20, 40, 60 ms
  auto slow = open_synthetic("synthetic:?frames=3&width=64&height=48&live=1&fps=2");
  ASSERT_TRUE(slow->next(*f, std::chrono::milliseconds(10)).is_ok());  // frame 0 is due at once
  EXPECT_EQ(slow->next(*f, std::chrono::milliseconds(10)).code(), StatusCode::kTimeout);
}

}  // namespace
}  // namespace ep::drivers
