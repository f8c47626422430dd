// The up direction from one depth image: on the real kitchen (floor, table, counters), on the
// synthetic room, and refusals.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <chrono>
#include <vector>

#include "embodied/core/alloc_stats.h"
#include "embodied/eval/trajectory_metrics.h"
#include "embodied/odometry/up_estimate.h"
#include "odometry/odometry_test_support.h"

namespace ep::odometry {
namespace {

constexpr auto kWait = std::chrono::milliseconds(5000);

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  auto d = eval::angle_between_deg(a, b);
  return d.has_value() ? *d : 1e9;
}

// The first frames of the 7-Scenes kitchen: the dataset's gravity, seen from each camera.
TEST(UpEstimate, RealKitchenWithinTwoDegreesOfTheDatasetsGravity) {
  EP_REQUIRE_SHARED_DATA("7scenes-redkitchen-seq");
  auto src = support::open_source("frames:" + data_dir + "/7scenes-redkitchen-seq");
  ASSERT_TRUE(src.source);
  auto est = UpEstimator::create(640, 480);
  ASSERT_TRUE(est.has_value()) << est.status().message();
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(src.source->next(src.frame, kWait).is_ok());
    auto up = est->estimate(support::depth_view(src.frame));
    ASSERT_TRUE(up.has_value()) << up.status().message();
    const double err = angle_deg(up->up, support::source_up_in_camera(src.frame));
    EXPECT_LE(err, 2.0) << "frame " << i << ": " << up->horizontal_planes << " horizontal planes ("
                        << up->horizontal_inliers << " points), " << up->vertical_planes << " vertical";
    EXPECT_GE(up->horizontal_planes, 1u);
  }
}

TEST(UpEstimate, SyntheticRoomIsExact) {
  auto src = support::open_source("synthetic:?frames=4&width=320&height=240");
  ASSERT_TRUE(src.source);
  auto est = UpEstimator::create(320, 240);
  ASSERT_TRUE(est.has_value());
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(src.source->next(src.frame, kWait).is_ok());
    auto up = est->estimate(support::depth_view(src.frame));
    ASSERT_TRUE(up.has_value()) << up.status().message();
    // Millimetre depth quantisation on planes metres across: well under a tenth of a degree.
    EXPECT_LE(angle_deg(up->up, support::source_up_in_camera(src.frame)), 0.3) << "frame " << i;
    EXPECT_GE(up->vertical_planes, 1u) << "the walls";
  }
}

TEST(UpEstimate, SameImageSameAnswerAndNoAllocation) {
  auto src = support::open_source("synthetic:?frames=1&width=160&height=120");
  ASSERT_TRUE(src.source);
  ASSERT_TRUE(src.source->next(src.frame, kWait).is_ok());
  auto est = UpEstimator::create(320, 240);
  ASSERT_TRUE(est.has_value());
  auto first = est->estimate(support::depth_view(src.frame));
  ASSERT_TRUE(first.has_value());
  alloc::register_project_thread();
  const alloc::Counts before = alloc::snapshot();
  auto again = est->estimate(support::depth_view(src.frame));
  const alloc::Counts used = alloc::difference(alloc::snapshot(), before);
  ASSERT_TRUE(again.has_value());
  EXPECT_EQ(used.project(), 0u);
  EXPECT_EQ(first->up, again->up);
}

TEST(UpEstimate, RefusesAFrameWithoutPlanesOrDepth) {
  auto est = UpEstimator::create(64, 48);
  ASSERT_TRUE(est.has_value());
  std::vector<uint16_t> none(64 * 48, 0);
  DepthView d{none.data(), 64, 48, 1000, 50, 50, 31.5, 23.5};
  EXPECT_EQ(est->estimate(d).status().code(), StatusCode::kNotFound);
  d.width = 65;
  EXPECT_EQ(est->estimate(d).status().code(), StatusCode::kInvalidArgument);
  d.width = 64;
  d.depth = nullptr;
  EXPECT_EQ(est->estimate(d).status().code(), StatusCode::kInvalidArgument);
  // A wall seen straight on (its normal is the view axis, 90 degrees from image up): no floor.
  std::vector<uint16_t> wall(64 * 48, 1500);
  d.depth = wall.data();
  EXPECT_EQ(est->estimate(d).status().code(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace ep::odometry
