// AP tables worked out by hand (the numbers in the comments).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "embodied/eval/detection_ap.h"

namespace ep::eval {
namespace {

Box9 cube(double x, double y = 0, double z = 0, double side = 1) { return Box9{{x, y, z}, {side, side, side}, {}}; }

const ClassAp* find(const DetectionApReport& r, int32_t label) {
  for (const ClassAp& c : r.classes)
    if (c.label == label) return &c;
  return nullptr;
}

TEST(VocAp, AllPointInterpolation) {
  // recall .5 .5 1 1, precision 1 .5 2/3 .5: 0.5 * 1 + 0.5 * 2/3.
  const double r[] = {0.5, 0.5, 1, 1}, p[] = {1, 0.5, 2.0 / 3, 0.5};
  EXPECT_NEAR(voc_all_point_ap(r, p), 0.5 + 1.0 / 3, 1e-12);
  const double r2[] = {0.5, 0.5, 0.5, 0.5}, p2[] = {1, 0.5, 1.0 / 3, 0.25};
  EXPECT_NEAR(voc_all_point_ap(r2, p2), 0.5, 1e-12);
  EXPECT_EQ(voc_all_point_ap({}, {}), 0.0);
}

TEST(DetectionAp, DuplicatesAreFalsePositivesAndThresholdsMatchIndependently) {
  // GT at x = 0 and x = 10. Detections by score: exact hit on g1 (.9), the same again (.8,
  // a duplicate), g2 shifted by half a side (.7, IoU 1/3), nothing (.6).
  SceneDetections s;
  s.ground_truth = {{cube(0), 0}, {cube(10), 0}};
  s.detections = {{cube(0), 0, 0.8}, {cube(10.5), 0, 0.7}, {cube(0), 0, 0.9}, {cube(50), 0, 0.6}};
  auto r = evaluate_detection_ap(std::span(&s, 1));
  ASSERT_TRUE(r.has_value()) << r.status().message();
  ASSERT_EQ(r->classes.size(), 1u);
  const ClassAp& c = r->classes[0];
  EXPECT_EQ(c.ground_truth, 2u);
  EXPECT_EQ(c.detections, 4u);
  // @0.25: TP FP TP FP -> AP 0.5 + 0.5 * 2/3, recall 1.
  EXPECT_NEAR(c.ap[0], 5.0 / 6, 1e-12);
  EXPECT_NEAR(c.recall[0], 1.0, 1e-12);
  // @0.5: TP FP FP FP -> AP 0.5, recall 0.5.
  EXPECT_NEAR(c.ap[1], 0.5, 1e-12);
  EXPECT_NEAR(c.recall[1], 0.5, 1e-12);
  EXPECT_NEAR(r->mean_ap[0], 5.0 / 6, 1e-12);
  EXPECT_NEAR(r->mean_recall[1], 0.5, 1e-12);
}

TEST(DetectionAp, NoFallbackToTheSecondBestGroundTruth) {
  // g1 at 0 and g2 at 0.4 overlap. d1 (.9) sits on g1. d2 (.8) sits at 0.1: its best GT is g1
  // (IoU .9/1.1), already taken, so it is a false positive although IoU(d2, g2) = .7/1.3 > .5.
  SceneDetections s;
  s.ground_truth = {{cube(0), 3}, {cube(0.4), 3}};
  s.detections = {{cube(0), 3, 0.9}, {cube(0.1), 3, 0.8}};
  auto r = evaluate_detection_ap(std::span(&s, 1));
  ASSERT_TRUE(r.has_value());
  // TP FP: recall .5 .5, precision 1 .5 -> AP .5; recall .5.
  EXPECT_NEAR(r->classes[0].ap[1], 0.5, 1e-12);
  EXPECT_NEAR(r->classes[0].recall[1], 0.5, 1e-12);
}

TEST(DetectionAp, TheThresholdIsStrict) {
  // Touching boxes have IoU exactly 0: not a match even at threshold 0.
  SceneDetections s;
  s.ground_truth = {{cube(0), 0}};
  s.detections = {{cube(1), 0, 0.5}};
  const double zero[] = {0.0};
  auto r = evaluate_detection_ap(std::span(&s, 1), zero);
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->classes[0].ap[0], 0.0);
  EXPECT_EQ(r->classes[0].recall[0], 0.0);
}

TEST(DetectionAp, ThinPredictionsAreClampedTo2Centimetres) {
  const Box9 thin{{0, 0, 0}, {1, 1, 1e-4}, {}};
  const Box9 clamped = sanitize_predicted_box(thin);
  EXPECT_EQ(clamped.size[0], 1.0);
  EXPECT_EQ(clamped.size[2], 0.02);
  const Box9 small{{0, 0, 0}, {0.01, 0.01, 0.01}, {}};  // every face 1e-4 m²
  EXPECT_EQ(sanitize_predicted_box(small).size[1], 0.02);
  const Box9 fine{{0, 0, 0}, {0.015, 0.015, 1}, {}};  // faces 2.25e-4, 0.015, 0.015: left alone
  EXPECT_EQ(sanitize_predicted_box(fine).size[0], 0.015);
  // A thin prediction on a 2 cm slab: IoU 0.005 as predicted, 1 once clamped.
  SceneDetections s;
  s.ground_truth = {{Box9{{0, 0, 0}, {1, 1, 0.02}, {}}, 0}};
  s.detections = {{thin, 0, 0.9}};
  auto r = evaluate_detection_ap(std::span(&s, 1));
  ASSERT_TRUE(r.has_value());
  EXPECT_NEAR(r->classes[0].ap[1], 1.0, 1e-12);
}

TEST(DetectionAp, ClassesWithoutGroundTruthAreDroppedAndWithoutDetectionsScoreZero) {
  // Two scenes. Class 0: one GT per scene; detections sorted over both scenes by score:
  // s1 hit (.9), s0 miss (.8), s0 hit (.7) -> TP FP TP: AP .5 + .5 * 2/3, recall 1.
  // Class 1: GT, no detections -> AP 0. Class 2: detections only -> dropped.
  // A dontcare GT (label -1) is ignored.
  std::vector<SceneDetections> scenes(2);
  scenes[0].ground_truth = {{cube(0), 0}, {cube(5), 1}, {cube(9), -1}};
  scenes[0].detections = {{cube(20), 0, 0.8}, {cube(0), 0, 0.7}, {cube(5), 2, 0.95}};
  scenes[1].ground_truth = {{cube(0), 0}};
  scenes[1].detections = {{cube(0), 0, 0.9}, {cube(5), 0, 0.1}};  // the .1 one matches nothing in scene 1
  auto r = evaluate_detection_ap(scenes);
  ASSERT_TRUE(r.has_value()) << r.status().message();
  ASSERT_EQ(r->classes.size(), 2u);
  EXPECT_EQ(find(*r, 2), nullptr);
  const ClassAp* c0 = find(*r, 0);
  ASSERT_NE(c0, nullptr);
  // TP FP TP FP: recall .5 .5 1 1, precision 1 .5 2/3 .5.
  EXPECT_NEAR(c0->ap[0], 5.0 / 6, 1e-12);
  EXPECT_NEAR(c0->recall[0], 1.0, 1e-12);
  const ClassAp* c1 = find(*r, 1);
  ASSERT_NE(c1, nullptr);
  EXPECT_EQ(c1->ap[0], 0.0);
  EXPECT_EQ(c1->recall[0], 0.0);
  EXPECT_NEAR(r->mean_ap[0], (5.0 / 6 + 0) / 2, 1e-12);
  EXPECT_NEAR(r->mean_recall[0], 0.5, 1e-12);
}

TEST(DetectionAp, NoGroundTruthAtAllGivesNanMeans) {
  SceneDetections s;
  s.detections = {{cube(0), 4, 0.5}};
  auto r = evaluate_detection_ap(std::span(&s, 1));
  ASSERT_TRUE(r.has_value());
  EXPECT_TRUE(r->classes.empty());
  EXPECT_TRUE(std::isnan(r->mean_ap[0]));
}

TEST(DetectionAp, RefusesBadInputNamingIt) {
  SceneDetections s;
  s.ground_truth = {{cube(0), 0}};
  s.detections = {{cube(0), 0, 0.5}, {Box9{{0, 0, 0}, {1, -1, 1}, {}}, 0, 0.5}};
  auto r = evaluate_detection_ap(std::span(&s, 1));
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(std::string(r.status().message()).find("scene 0 detection 1"), std::string::npos) << r.status().message();
  s.detections = {{cube(0), -2, 0.5}};
  EXPECT_FALSE(evaluate_detection_ap(std::span(&s, 1)).has_value());
  s.detections = {{cube(0), 0, std::nan("")}};
  EXPECT_FALSE(evaluate_detection_ap(std::span(&s, 1)).has_value());
  s.detections = {};
  const double bad[] = {1.0};
  EXPECT_FALSE(evaluate_detection_ap(std::span(&s, 1), bad).has_value());
}

}  // namespace
}  // namespace ep::eval
