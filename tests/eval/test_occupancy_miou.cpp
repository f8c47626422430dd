#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "embodied/eval/occupancy_miou.h"

namespace ep::eval {
namespace {

TEST(OccupancyMiou, AccumulatesOverSamplesWithAGeometricRowZero) {
  auto m = OccupancyMiou::create(5);
  ASSERT_TRUE(m.has_value());
  // Sample 1 (cell 4 ignored): (g, p) = (0,0) (1,1) (1,2) (2,2) - (0,1) (2,2) (0,0)
  //   row 0: TP 4, G 4, P 5; class 1: TP 1, G 2, P 2; class 2: TP 2, G 2, P 3.
  const std::vector<uint8_t> gt1 = {0, 1, 1, 2, 255, 0, 2, 0}, pred1 = {0, 1, 2, 2, 1, 1, 2, 0};
  // Sample 2: nothing occupied, one cell predicted as class 3: row 0 P 1; class 3 P 1.
  const std::vector<uint8_t> gt2(8, 0), pred2 = {0, 0, 0, 0, 0, 0, 0, 3};
  ASSERT_TRUE(m->add_sample(gt1, pred1).is_ok());
  ASSERT_TRUE(m->add_sample(gt2, pred2).is_ok());
  EXPECT_EQ(m->samples(), 2u);
  const auto rows = m->per_class();
  ASSERT_EQ(rows.size(), 5u);
  EXPECT_EQ(rows[0].true_positive, 4u);
  EXPECT_EQ(rows[0].ground_truth, 4u);
  EXPECT_EQ(rows[0].predicted, 6u);
  EXPECT_NEAR(rows[0].iou, 4.0 / 6, 1e-15);
  EXPECT_NEAR(rows[1].iou, 1.0 / 3, 1e-15);
  EXPECT_NEAR(rows[2].iou, 2.0 / 3, 1e-15);
  EXPECT_TRUE(rows[3].valid);
  EXPECT_EQ(rows[3].iou, 0.0);
  EXPECT_FALSE(rows[4].valid);  // never seen: NaN, skipped
  EXPECT_TRUE(std::isnan(rows[4].iou));
  // Mean over rows 0..3, row 0 included: (2/3 + 1/3 + 2/3 + 0) / 4.
  EXPECT_NEAR(m->mean_iou(), 5.0 / 12, 1e-15);
}

TEST(OccupancyMiou, IsDatasetLevelNotAPerSampleAverage) {
  auto m = OccupancyMiou::create(2);
  ASSERT_TRUE(m.has_value());
  // Class 1: sample A 1 of 1 right, sample B 1 of 3 right: pooled 2 / (4 + 2 - 2) = 0.5, while
  // the mean of the per-sample IoUs would be (1 + 1/3) / 2.
  ASSERT_TRUE(m->add_sample(std::vector<uint8_t>{1}, std::vector<uint8_t>{1}).is_ok());
  ASSERT_TRUE(m->add_sample(std::vector<uint8_t>{1, 1, 1}, std::vector<uint8_t>{1, 0, 0}).is_ok());
  EXPECT_NEAR(m->per_class()[1].iou, 0.5, 1e-15);
}

TEST(OccupancyMiou, NothingCountedGivesNan) {
  auto m = OccupancyMiou::create(3);
  ASSERT_TRUE(m.has_value());
  ASSERT_TRUE(m->add_sample(std::vector<uint8_t>{255, 0}, std::vector<uint8_t>{2, 0}).is_ok());
  EXPECT_TRUE(std::isnan(m->mean_iou()));
}

TEST(OccupancyMiou, RefusesLabelsOutsideTheClassesAndMismatchedGrids) {
  EXPECT_FALSE(OccupancyMiou::create(1).has_value());
  EXPECT_FALSE(OccupancyMiou::create(256).has_value());
  auto m = OccupancyMiou::create(5);
  ASSERT_TRUE(m.has_value());
  Status bad_gt = m->add_sample(std::vector<uint8_t>{0, 7}, std::vector<uint8_t>{0, 0});
  ASSERT_FALSE(bad_gt.is_ok());
  EXPECT_NE(std::string(bad_gt.message()).find("sample 0 cell 1: ground truth 7"), std::string::npos) << bad_gt.message();
  EXPECT_FALSE(m->add_sample(std::vector<uint8_t>{0}, std::vector<uint8_t>{255}).is_ok());
  EXPECT_FALSE(m->add_sample(std::vector<uint8_t>{0}, std::vector<uint8_t>{0, 0}).is_ok());
  EXPECT_EQ(m->samples(), 0u);
  EXPECT_EQ(m->per_class()[0].ground_truth, 0u);  // refused samples leave no trace
}

TEST(OccupancyGroundTruth, BuildsTheOfficialGrid) {
  // 2x2x2, index (x * 2 + y) * 2 + z.
  const OccupiedCell cells[] = {{0, 0, 1, 1}, {1, 1, 1, 4}, {1, 0, 0, 9}};
  std::vector<uint8_t> visible(8, 1);
  visible[2] = 0;  // cell (0, 1, 0)
  auto g = occupancy_ground_truth({2, 2, 2}, cells, visible, 5);
  ASSERT_TRUE(g.has_value()) << g.status().message();
  const std::vector<uint8_t> want = {0, 1, 255, 0, 255, 0, 0, 4};
  EXPECT_EQ(*g, want);
  auto all_visible = occupancy_ground_truth({2, 2, 2}, cells, {}, 5);
  ASSERT_TRUE(all_visible.has_value());
  EXPECT_EQ((*all_visible)[2], 0);
  const OccupiedCell outside[] = {{0, 2, 0, 1}};
  auto bad = occupancy_ground_truth({2, 2, 2}, outside, {}, 5);
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(std::string(bad.status().message()).find("row 0 cell (0, 2, 0) outside 2x2x2"), std::string::npos);
  EXPECT_FALSE(occupancy_ground_truth({2, 2, 2}, cells, std::vector<uint8_t>(7, 1), 5).has_value());
}

}  // namespace
}  // namespace ep::eval
