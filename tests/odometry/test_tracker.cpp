// The odometry tracker end to end on lavapipe: a short real segment (7-Scenes) and the
// synthetic walk within stated bounds, tracking loss (a frame without depth, a 1 m jump for
// one frame, a lasting jump) refused, counted and recovered, bad input changing nothing, and no
// allocation after start-up.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <chrono>
#include <cstring>
#include <vector>

#include "embodied/core/alloc_stats.h"
#include "embodied/drivers/synthetic/room_scene.h"
#include "embodied/eval/trajectory_metrics.h"
#include "embodied/odometry/tracker.h"
#include "odometry/odometry_test_support.h"
#include "support/vk_fixture.h"

namespace ep::odometry {
namespace {

constexpr auto kWait = std::chrono::milliseconds(5000);

// The synthetic room at 320 x 240 along a path of `path_frames` (a step of 2.9 cm and 1.2
// degrees at 300), rendered here so that tests can move the camera where they like.
class SyntheticWalk {
 public:
  static constexpr uint32_t kW = 320, kH = 240;
  static constexpr double kF = 262.5;
  explicit SyntheticWalk(uint64_t path_frames = 300) : n_(path_frames), depth_(size_t(kW) * kH), bgr_(depth_.size() * 3) {}
  Eigen::Matrix4d truth(uint64_t i) const { return drivers::synthetic::camera_path_pose(i, n_); }
  const DepthView& render(const Eigen::Matrix4d& pose) {
    drivers::synthetic::render_view(drivers::synthetic::default_room(), pose, kF, kF, (kW - 1) / 2.0, (kH - 1) / 2.0,
                                    kW, kH, 1000.f, bgr_.data(), depth_.data());
    view_ = DepthView{depth_.data(), kW, kH, 1000.0, kF, kF, (kW - 1) / 2.0, (kH - 1) / 2.0};
    return view_;
  }
  const DepthView& frame(uint64_t i) { return render(truth(i)); }
  std::vector<uint16_t>& depth() { return depth_; }

 private:
  uint64_t n_;
  std::vector<uint16_t> depth_;
  std::vector<uint8_t> bgr_;
  DepthView view_;
};

OdometryConfig small_config() {
  OdometryConfig c;
  c.max_width = SyntheticWalk::kW;
  c.max_height = SyntheticWalk::kH;
  return c;
}

std::unique_ptr<Tracker> make_tracker(const OdometryConfig& c) {
  auto t = Tracker::create(test::device(), test::kernels(), c);
  EXPECT_TRUE(t.has_value()) << t.status().message();
  return t ? std::move(t).value() : nullptr;
}

// The estimate against the truth, both relative to the first frame.
double position_error_m(const Eigen::Matrix4d& est, const Eigen::Matrix4d& truth0, const Eigen::Matrix4d& truth) {
  return (est.topRightCorner<3, 1>() - (truth0.inverse() * truth).topRightCorner<3, 1>()).norm();
}

class TrackerTest : public test::VkTest {};

// 30 consecutive real Kinect frames: ATE under 1 cm, RPE median under 3 mm and 0.3 degrees
// (measured on lavapipe: 2 mm, 1.2 mm, 0.03 degrees), none lost.
TEST_F(TrackerTest, RealKitchenThirtyFrames) {
  EP_REQUIRE_SHARED_DATA("7scenes-redkitchen-seq");
  auto src = support::open_source("frames:" + data_dir + "/7scenes-redkitchen-seq");
  ASSERT_TRUE(src.source);
  auto tracker = make_tracker(OdometryConfig{});
  ASSERT_TRUE(tracker);
  std::vector<Eigen::Matrix4d> gt, est;
  for (int i = 0; i < 30; ++i) {
    ASSERT_TRUE(src.source->next(src.frame, kWait).is_ok());
    auto r = tracker->track(support::depth_view(src.frame));
    ASSERT_TRUE(r.has_value()) << r.status().message();
    ASSERT_TRUE(r->has_pose()) << "frame " << i << ": " << r->reason.message();
    gt.push_back(src.frame.cam2global);
    est.push_back(r->pose);
  }
  auto ate = eval::absolute_trajectory_error(gt, est);
  auto rpe = eval::relative_pose_error(gt, est);
  ASSERT_TRUE(ate.has_value() && rpe.has_value());
  EXPECT_LE(ate->rmse_m, 0.01);
  EXPECT_LE(rpe->median_translation_m, 0.003);
  EXPECT_LE(rpe->median_rotation_deg, 0.3);
  EXPECT_EQ(tracker->counters().lost, 0u);
  EXPECT_EQ(tracker->counters().tracked, 30u);
}

// The synthetic walk (exact depth to the millimetre): 30 frames within 5 mm and 0.2 degrees.
TEST_F(TrackerTest, SyntheticWalk) {
  SyntheticWalk walk;
  auto tracker = make_tracker(small_config());
  ASSERT_TRUE(tracker);
  std::vector<Eigen::Matrix4d> gt, est;
  for (uint64_t i = 0; i < 30; ++i) {
    auto r = tracker->track(walk.frame(i));
    ASSERT_TRUE(r.has_value()) << r.status().message();
    ASSERT_TRUE(r->has_pose()) << "frame " << i << ": " << r->reason.message();
    gt.push_back(walk.truth(i));
    est.push_back(r->pose);
  }
  auto ate = eval::absolute_trajectory_error(gt, est);
  auto rpe = eval::relative_pose_error(gt, est);
  ASSERT_TRUE(ate.has_value() && rpe.has_value());
  EXPECT_LE(ate->rmse_m, 0.005);
  EXPECT_LE(rpe->max_translation_m, 0.003);
  EXPECT_LE(rpe->median_rotation_deg, 0.2);
  const Eigen::Matrix4d drift = (gt[0].inverse() * gt.back()).inverse() * est.back();
  EXPECT_LE(eval::rotation_angle_deg(drift.topLeftCorner<3, 3>()), 0.5);
}

// A frame with no valid depth, then a frame rendered 1 m away: both refused with their
// reason, counted, and the frames after them tracked as before.
TEST_F(TrackerTest, RefusesAFrameWithoutDepthAndAOneMetreJumpThenRecovers) {
  SyntheticWalk walk;
  auto tracker = make_tracker(small_config());
  ASSERT_TRUE(tracker);
  for (uint64_t i = 0; i < 20; ++i) {
    const DepthView* view = &walk.frame(i);
    if (i == 8) {
      std::fill(walk.depth().begin(), walk.depth().end(), uint16_t(0));
    } else if (i == 14) {
      Eigen::Matrix4d jumped = walk.truth(i);
      jumped.topRightCorner<3, 1>() += Eigen::Vector3d(0.8, -0.6, 0);  // 1 m sideways
      view = &walk.render(jumped);
    }
    auto r = tracker->track(*view);
    ASSERT_TRUE(r.has_value()) << r.status().message();
    if (i == 8 || i == 14) {
      EXPECT_EQ(r->state, TrackState::kLost) << "frame " << i;
      EXPECT_NE(std::strstr(r->reason.message(), "tracking lost"), nullptr) << r->reason.message();
      continue;
    }
    ASSERT_TRUE(r->has_pose()) << "frame " << i << ": " << r->reason.message();
    EXPECT_LE(position_error_m(r->pose, walk.truth(0), walk.truth(i)), 0.01) << "frame " << i;
  }
  EXPECT_EQ(tracker->counters().lost, 2u);
  EXPECT_EQ(tracker->counters().tracked, 18u);
  EXPECT_EQ(tracker->counters().resets, 0u);
}

// The camera jumps 1 m and stays there: refused until the model restarts (reset_after frames),
// then tracked again, consistently with its new start.
TEST_F(TrackerTest, ALastingJumpRestartsTheModel) {
  SyntheticWalk walk;
  OdometryConfig c = small_config();
  c.bounds.reset_after = 3;
  auto tracker = make_tracker(c);
  ASSERT_TRUE(tracker);
  const Eigen::Vector3d jump(0.8, -0.6, 0);
  Eigen::Matrix4d restart_truth = Eigen::Matrix4d::Identity(), restart_est = Eigen::Matrix4d::Identity();
  std::vector<TrackState> states;
  for (uint64_t i = 0; i < 20; ++i) {
    Eigen::Matrix4d truth = walk.truth(i);
    if (i >= 10) truth.topRightCorner<3, 1>() += jump;
    auto r = tracker->track(walk.render(truth));
    ASSERT_TRUE(r.has_value()) << r.status().message();
    states.push_back(r->state);
    if (r->state == TrackState::kReset) {
      restart_truth = truth;
      restart_est = walk.truth(9);  // the model restarts at the last tracked pose
      restart_est = walk.truth(0).inverse() * restart_est;
    }
    if (i > 12 && r->has_pose()) {
      // Relative to the restart, the motion is right.
      const Eigen::Vector3d want = (restart_truth.inverse() * truth).topRightCorner<3, 1>();
      const Eigen::Vector3d got = (restart_est.inverse() * r->pose).topRightCorner<3, 1>();
      EXPECT_LE((got - want).norm(), 0.02) << "frame " << i;
    }
  }
  for (uint64_t i = 0; i < 10; ++i) EXPECT_TRUE(states[i] == TrackState::kTracked || states[i] == TrackState::kStarted);
  EXPECT_EQ(states[10], TrackState::kLost);
  EXPECT_EQ(states[11], TrackState::kLost);
  EXPECT_EQ(states[12], TrackState::kReset);
  for (uint64_t i = 13; i < 20; ++i) EXPECT_EQ(states[i], TrackState::kTracked) << "frame " << i;
  EXPECT_EQ(tracker->counters().resets, 1u);
  EXPECT_EQ(tracker->counters().lost, 3u);
}

TEST_F(TrackerTest, BadInputChangesNothing) {
  SyntheticWalk walk;
  auto tracker = make_tracker(small_config());
  ASSERT_TRUE(tracker);
  ASSERT_TRUE(tracker->track(walk.frame(0)).has_value());
  DepthView big = walk.frame(1);
  big.width = SyntheticWalk::kW + 2;
  EXPECT_EQ(tracker->track(big).status().code(), StatusCode::kInvalidArgument);
  DepthView nan = walk.frame(1);
  nan.fx = NAN;
  EXPECT_EQ(tracker->track(nan).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(tracker->counters().frames, 1u);
  auto r = tracker->track(walk.frame(1));
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->state, TrackState::kTracked);
  EXPECT_LE(position_error_m(r->pose, walk.truth(0), walk.truth(1)), 0.005);
}

// After start-up (the first frame included: pipelines compile at first use), tracking makes
// no heap allocation on this thread and creates no Vulkan object.
TEST_F(TrackerTest, NoAllocationAfterStartUp) {
  ASSERT_TRUE(alloc::hooks_installed());
  SyntheticWalk walk;
  auto tracker = make_tracker(small_config());
  ASSERT_TRUE(tracker);
  ASSERT_TRUE(tracker->track(walk.frame(0)).has_value());
  ASSERT_TRUE(tracker->track(walk.frame(1)).has_value());
  test::device().seal();
  const alloc::Counts before = alloc::snapshot();
  const vk::CreationCounts vk_before = test::device().creation_counts();
  size_t failures = 0;
  for (uint64_t i = 2; i < 8; ++i) {
    const DepthView& v = walk.frame(i);
    if (i == 5) std::fill(walk.depth().begin(), walk.depth().end(), uint16_t(0));  // a refusal too
    auto r = tracker->track(v);
    failures += !r.has_value();
  }
  const alloc::Counts used = alloc::difference(alloc::snapshot(), before);
  const vk::CreationCounts vk_after = test::device().creation_counts();
  test::device().unseal_for_teardown();
  EXPECT_EQ(failures, 0u);
  EXPECT_EQ(used.project(), 0u) << "heap allocations while tracking";
  EXPECT_EQ(vk_after.objects, vk_before.objects);
  EXPECT_EQ(vk_after.allocations, vk_before.allocations);
  EXPECT_EQ(tracker->counters().lost, 1u);
}

}  // namespace
}  // namespace ep::odometry
