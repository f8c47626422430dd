#include <gtest/gtest.h>

#include <vector>

#include "embodied/eval/grounding_metric.h"

namespace ep::eval {
namespace {

Box9 cube(double x) { return Box9{{x, 0, 0}, {1, 1, 1}, {}}; }

GroundingPrompt prompt(std::string text, std::vector<Box9> boxes, std::vector<double> scores,
                       std::vector<Box9> targets, size_t distractors) {
  return {std::move(text), std::move(boxes), std::move(scores), std::move(targets), distractors};
}

TEST(GroundingMetric, ViewDependenceIsAnExactWordMatch) {
  EXPECT_TRUE(is_view_dependent("the chair in front of the door"));
  EXPECT_TRUE(is_view_dependent("the leftmost lamp"));
  EXPECT_TRUE(is_view_dependent("looking\tat the tv"));
  EXPECT_TRUE(is_view_dependent("the\xC2\xA0left one"));  // NBSP separates words, as str.split() does
  EXPECT_FALSE(is_view_dependent("the chair to the left, near the door"));
  EXPECT_FALSE(is_view_dependent("Left of the bed"));
  EXPECT_FALSE(is_view_dependent("the backpack"));
  EXPECT_FALSE(is_view_dependent(""));
}

TEST(GroundingMetric, TopOneAndTopTenHitRatesPerSplit) {
  std::vector<GroundingPrompt> p;
  // 1: view-dependent, unique, easy. Best score far away, the target second: top-10 hit only.
  p.push_back(prompt("find the chair left of the door", {cube(20), cube(0)}, {0.9, 0.5}, {cube(0)}, 0));
  // 2: hard (5 distractors), multi. Half a side off: IoU 1/3, a hit at 0.25 only.
  p.push_back(prompt("the lamp above the table", {cube(0.5)}, {0.8}, {cube(0)}, 5));
  // 3: easy, multi, two targets: the top box is the second target.
  p.push_back(prompt("select the bed", {cube(9), cube(5)}, {0.1, 0.7}, {cube(0), cube(5)}, 2));
  // 4: easy (3 distractors is not hard), multi; the right box ranks 11th: a miss.
  std::vector<Box9> boxes;
  std::vector<double> scores;
  for (int i = 0; i < 10; ++i) boxes.push_back(cube(30 + 2 * i)), scores.push_back(0.9 - 0.01 * i);
  boxes.push_back(cube(0)), scores.push_back(0.05);
  p.push_back(prompt("the chair to the left, near the door", boxes, scores, {cube(0)}, 3));

  auto r = evaluate_grounding(p);
  ASSERT_TRUE(r.has_value()) << r.status().message();
  EXPECT_EQ(r->top_k, 10u);
  ASSERT_EQ(r->splits.size(), 7u);
  const GroundingSplit& all = *r->find("Overall");
  EXPECT_EQ(all.prompts, 4u);
  EXPECT_DOUBLE_EQ(all.top1[0], 2.0 / 4);   // prompts 2, 3
  EXPECT_DOUBLE_EQ(all.top1[1], 1.0 / 4);   // prompt 3
  EXPECT_DOUBLE_EQ(all.topk[0], 3.0 / 4);   // prompts 1, 2, 3
  EXPECT_DOUBLE_EQ(all.topk[1], 2.0 / 4);   // prompts 1, 3
  const GroundingSplit& easy = *r->find("Easy");
  EXPECT_EQ(easy.prompts, 3u);
  EXPECT_DOUBLE_EQ(easy.topk[0], 2.0 / 3);
  const GroundingSplit& hard = *r->find("Hard");
  EXPECT_EQ(hard.prompts, 1u);
  EXPECT_DOUBLE_EQ(hard.topk[0], 1.0);
  EXPECT_DOUBLE_EQ(hard.topk[1], 0.0);
  const GroundingSplit& dep = *r->find("View-Dep");
  EXPECT_EQ(dep.prompts, 1u);
  EXPECT_DOUBLE_EQ(dep.top1[0], 0.0);
  EXPECT_DOUBLE_EQ(dep.topk[0], 1.0);
  EXPECT_EQ(r->find("View-Indep")->prompts, 3u);
  EXPECT_DOUBLE_EQ(r->find("View-Indep")->topk[0], 2.0 / 3);
  EXPECT_EQ(r->find("Unique")->prompts, 1u);
  EXPECT_EQ(r->find("Multi")->prompts, 3u);
  EXPECT_EQ(r->find("Multi")->topk_hits[0], 2u);
}

TEST(GroundingMetric, EmptySplitsScoreZeroAndTiesKeepTheLowerIndex) {
  // Equal scores: box 0 (a miss) ranks first, so top-1 misses; top-2 finds box 1.
  std::vector<GroundingPrompt> p = {prompt("the bed", {cube(7), cube(0)}, {0.5, 0.5}, {cube(0)}, 0)};
  const double thr[] = {0.25};
  auto r = evaluate_grounding(p, thr, 2);
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->find("Overall")->top1[0], 0.0);
  EXPECT_EQ(r->find("Overall")->topk[0], 1.0);
  EXPECT_EQ(r->find("Hard")->prompts, 0u);
  EXPECT_EQ(r->find("Hard")->topk[0], 0.0);
}

TEST(GroundingMetric, RefusesInconsistentPrompts) {
  std::vector<GroundingPrompt> p = {prompt("a", {cube(0)}, {}, {cube(0)}, 0)};
  auto r = evaluate_grounding(p);
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(std::string(r.status().message()).find("prompt 0: 1 boxes but 0 scores"), std::string::npos);
  p = {prompt("a", {cube(0)}, {0.5}, {}, 0)};
  EXPECT_FALSE(evaluate_grounding(p).has_value());
  p = {prompt("a", {Box9{{0, 0, 0}, {1, 1, -1}, {}}}, {0.5}, {cube(0)}, 0)};
  EXPECT_FALSE(evaluate_grounding(p).has_value());
}

}  // namespace
}  // namespace ep::eval
