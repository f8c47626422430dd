#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "embodied/core/alloc_stats.h"
#include "nms_case.h"
#include "embodied/perception/bev_iou.h"
#include "embodied/perception/rotated_nms.h"

namespace ep::test {
namespace {

using perception::BevRect;
using perception::NmsOptions;
constexpr double kPi = std::numbers::pi;

double iou(BevRect a, BevRect b) { return perception::bev_iou(perception::make_bev_box(a), perception::make_bev_box(b)); }
double area(BevRect a, BevRect b) {
  return perception::bev_intersection_area(perception::make_bev_box(a), perception::make_bev_box(b));
}

std::vector<uint32_t> candidates(const NmsRun& r) {
  std::vector<uint32_t> out;
  for (const NmsRow& row : r.rows) out.push_back(row.candidate);
  return out;
}

TEST(BevIou, HandCases) {
  EXPECT_NEAR(iou({0, 0, 1, 1, 0}, {0, 0, 1, 1, 0}), 1.0, 1e-12);
  EXPECT_NEAR(iou({0, 0, 1, 1, 0}, {0.5, 0, 1, 1, 0}), 1.0 / 3, 1e-12);
  EXPECT_EQ(iou({0, 0, 1, 1, 0}, {1, 0, 1, 1, 0}), 0.0);  // touching edges
  EXPECT_EQ(iou({0, 0, 1, 1, 0}, {3, 0, 1, 1, 0.3}), 0.0);
  EXPECT_NEAR(iou({0, 0, 2, 1, 0}, {0, 0, 2, 1, kPi / 2}), 1.0 / 3, 1e-12);
  EXPECT_NEAR(iou({0, 0, 2, 1, 0.3}, {0, 0, 2, 1, 0.3 + kPi}), 1.0, 1e-12);
  EXPECT_NEAR(iou({0, 0, 2, 2, 0.7}, {0, 0, 1, 1, 0.7}), 0.25, 1e-12);
}

TEST(BevIou, FortyFiveDegreeOverlapsHaveTheirKnownAreas) {
  // A unit square and itself turned 45 degrees: a regular octagon of area 2 (sqrt 2 - 1).
  const double octagon = 2 * (std::sqrt(2.0) - 1);
  EXPECT_NEAR(area({0, 0, 1, 1, 0}, {0, 0, 1, 1, kPi / 4}), octagon, 1e-12);
  EXPECT_NEAR(iou({0, 0, 1, 1, 0}, {0, 0, 1, 1, kPi / 4}), octagon / (2 - octagon), 1e-12);
  // Two 4 x 1 strips crossing at 45 degrees: a rhombus of area 1 / sin 45 = sqrt 2.
  EXPECT_NEAR(area({0, 0, 4, 1, 0}, {0, 0, 4, 1, kPi / 4}), std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(iou({0, 0, 4, 1, 0}, {0, 0, 4, 1, kPi / 4}), std::sqrt(2.0) / (8 - std::sqrt(2.0)), 1e-12);
}

TEST(BevIou, TheThresholdTestGivesTheIousAnswerAndSkipsMostClippings) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> pos(-1, 1), size(0.002, 2), angle(-4, 4), u(0, 1);
  int exact = 0, tests = 0;
  for (int i = 0; i < 20000; ++i) {
    const BevRect ra{pos(rng), pos(rng), size(rng), size(rng), angle(rng)};
    // Half the pairs are near copies, whose IoU lands anywhere, often near the thresholds.
    const BevRect rb = i % 2 ? BevRect{pos(rng) * 0.3, pos(rng) * 0.3, size(rng), size(rng), angle(rng)}
                             : BevRect{ra.x + 0.1 * ra.dx * pos(rng), ra.y + 0.1 * ra.dy * pos(rng),
                                       ra.dx * (0.8 + 0.4 * u(rng)), ra.dy * (0.8 + 0.4 * u(rng)),
                                       ra.angle + 0.3 * pos(rng)};
    const auto a = perception::make_bev_box(ra), b = perception::make_bev_box(rb);
    const double v = perception::bev_iou(a, b);
    for (double thr : {0.0, 0.1, 0.5, 0.9}) {
      const auto t = perception::bev_iou_above(a, b, thr);
      ASSERT_EQ(t.above, v > thr) << "case " << i << " iou " << v << " thr " << thr;
      if (thr == 0.5) {
        exact += t.exact;
        ++tests;
      }
    }
  }
  EXPECT_LT(exact, tests * 3 / 4);  // the bound settles a good part of them (about half here)
}

TEST(RotatedNms, OverlappingBoxesOfOneClassKeepTheBetter) {
  NmsCase c;
  c.add(0, 0, 1, 1, 0, {0.3f});
  c.add(0.1f, 0, 1, 1, 0, {0.6f});  // IoU 0.9 / 1.1
  const NmsRun r = run_nms(c);
  ASSERT_TRUE(r.status.is_ok()) << r.status.message();
  EXPECT_EQ(r.rows, (std::vector<NmsRow>{{1, 0, 0.6f}}));
  EXPECT_EQ(r.summary.overlap_pairs, 1u);
}

TEST(RotatedNms, DifferentClassesDoNotSuppressEachOther) {
  NmsCase c;
  c.num_classes = 2;
  c.add(0, 0, 1, 1, 0, {0.3f, 0.0f});
  c.add(0.1f, 0, 1, 1, 0, {0.0f, 0.6f});
  c.add(0.05f, 0, 1, 1, 0, {0.2f, 0.0f});  // suppressed by box 0 in class 0
  const NmsRun r = run_nms(c);
  EXPECT_EQ(r.rows, (std::vector<NmsRow>{{0, 0, 0.3f}, {1, 1, 0.6f}}));
}

TEST(RotatedNms, FortyFiveDegreeOverlapSuppressesAndCrossingStripsDoNot) {
  NmsCase c;
  c.add(0, 0, 1, 1, 0, {0.5f});
  c.add(0, 0, 1, 1, float(kPi / 4), {0.4f});  // IoU 0.707
  c.add(5, 5, 4, 1, 0, {0.5f});
  c.add(5, 5, 4, 1, float(kPi / 4), {0.4f});  // IoU 0.215
  EXPECT_EQ(candidates(run_nms(c)), (std::vector<uint32_t>{0, 2, 3}));
}

TEST(RotatedNms, IouExactlyAtTheThresholdIsNotSuppressed) {
  NmsCase c;
  c.add(0, 0, 3, 1, 0, {0.5f});
  c.add(1, 0, 3, 1, 0, {0.6f});  // inter 2, union 4: IoU 0.5 exactly
  EXPECT_EQ(iou({0, 0, 3, 1, 0}, {1, 0, 3, 1, 0}), 0.5);
  EXPECT_EQ(candidates(run_nms(c)), (std::vector<uint32_t>{1, 0}));
  NmsCase d;
  d.add(0, 0, 3, 1, 0, {0.5f});
  d.add(0.999f, 0, 3, 1, 0, {0.6f});  // just above 0.5
  EXPECT_EQ(candidates(run_nms(d)), (std::vector<uint32_t>{1}));
}

TEST(RotatedNms, ScoreExactlyAtTheThresholdIsDropped) {
  NmsCase c;
  c.num_classes = 2;
  c.add(0, 0, 1, 1, 0, {0.01f, std::nextafter(0.01f, 1.0f)});
  c.add(5, 0, 1, 1, 0, {0.02f, 0.01f});
  const NmsRun r = run_nms(c);
  EXPECT_EQ(r.rows, (std::vector<NmsRow>{{1, 0, 0.02f}, {0, 1, std::nextafter(0.01f, 1.0f)}}));
  EXPECT_EQ(r.summary.active_candidates, 2u);
}

TEST(RotatedNms, EqualScoresKeepTheLowerCandidateFirst) {
  NmsCase c;
  c.add(5, 5, 1, 1, 0, {0.3f});
  c.add(0.05f, 0, 1, 1, 0, {0.3f});
  c.add(0, 0, 1, 1, 0, {0.3f});
  c.add(9, 9, 1, 1, 0, {0.3f});
  // 1 and 2 tie and overlap: 1 is first, so 2 goes.
  EXPECT_EQ(candidates(run_nms(c)), (std::vector<uint32_t>{0, 1, 3}));
}

TEST(RotatedNms, OrderWithinAClassFollowsTheScoreToTheLastBit) {
  // Scores one ulp apart, in scrambled rows; boxes apart, so all are kept, in score order.
  NmsCase c;
  const int permutation[6] = {3, 0, 5, 1, 4, 2};
  float s[6];
  s[0] = 0.3f;
  for (int k = 1; k < 6; ++k) s[k] = std::nextafter(s[k - 1], 1.0f);
  for (int k = 0; k < 6; ++k) c.add(3.0f * k, 0, 1, 1, 0, {s[permutation[k]]});
  EXPECT_EQ(candidates(run_nms(c)), (std::vector<uint32_t>{2, 4, 0, 5, 3, 1}));
  // Overlapping, the best by one ulp wins.
  NmsCase d;
  d.add(0, 0, 1, 1, 0, {s[3]});
  d.add(0, 0, 1, 1, 0, {s[4]});
  d.add(0, 0, 1, 1, 0, {s[2]});
  EXPECT_EQ(candidates(run_nms(d)), (std::vector<uint32_t>{1}));
}

TEST(RotatedNms, GreedyChainKeepsTheBoxWhoseSuppressorWasSuppressed) {
  NmsCase c;  // IoU(A,B) = IoU(B,C) = 0.6, IoU(A,C) = 1/3
  c.add(0, 0, 4, 1, 0, {0.9f});
  c.add(1, 0, 4, 1, 0, {0.8f});
  c.add(2, 0, 4, 1, 0, {0.7f});
  EXPECT_EQ(candidates(run_nms(c)), (std::vector<uint32_t>{0, 2}));
}

TEST(RotatedNms, OutputOrderIsClassThenDescendingScore) {
  NmsCase c;
  c.num_classes = 3;
  c.add(0, 0, 1, 1, 0, {0.3f, 0.01f, 0.2f});
  c.add(0.05f, 0, 1, 1, 0, {0.4f, 0.5f, 0.0f});
  c.add(5, 5, 1, 1, 0, {0.3f, 0.02f, 0.0f});
  const NmsRun r = run_nms(c);
  EXPECT_EQ(r.rows, (std::vector<NmsRow>{{1, 0, 0.4f}, {2, 0, 0.3f}, {1, 1, 0.5f}, {2, 1, 0.02f}, {0, 2, 0.2f}}));
}

TEST(RotatedNms, PitchAndRollAreZeroUnlessKept) {
  NmsCase c;
  c.add(1, 2, 1, 1, 0.25f, {0.5f});
  const NmsRun official = run_nms(c);
  ASSERT_EQ(official.boxes.size(), 9u);
  EXPECT_EQ(official.boxes, (std::vector<float>{1, 2, 0.5f, 1, 1, 1, 0.25f, 0, 0}));
  NmsOptions keep;
  keep.keep_pitch_roll = true;
  EXPECT_EQ(run_nms(c, keep).boxes, (std::vector<float>{1, 2, 0.5f, 1, 1, 1, 0.25f, 0.1f, -0.2f}));
}

TEST(RotatedNms, OutputLimitKeepsTheHighestScoresInOrderAndReportsTheRest) {
  NmsCase c;
  c.num_classes = 2;
  c.add(0, 0, 1, 1, 0, {0.5f, 0.2f});
  c.add(3, 0, 1, 1, 0, {0.3f, 0.7f});
  c.add(6, 0, 1, 1, 0, {0.2f, 0.4f});
  // All six kept by NMS; the best three are 0.7, 0.5 and 0.4, written in output order.
  NmsOptions limit;
  limit.max_output_boxes = 3;
  const NmsRun r = run_nms(c, limit);
  EXPECT_EQ(r.rows, (std::vector<NmsRow>{{0, 0, 0.5f}, {1, 1, 0.7f}, {2, 1, 0.4f}}));
  EXPECT_EQ(r.summary.boxes, 3u);
  EXPECT_EQ(r.summary.dropped, 3u);
  // Ties at the cut: of the two 0.2 scores the earlier in output order stays.
  limit.max_output_boxes = 5;
  EXPECT_EQ(candidates(run_nms(c, limit)), (std::vector<uint32_t>{0, 1, 2, 1, 2}));
  EXPECT_EQ(run_nms(c, limit).rows[2], (NmsRow{2, 0, 0.2f}));
  // The output capacity limits the same way.
  const NmsRun small = run_nms(c, {}, UINT64_MAX, 2);
  EXPECT_EQ(small.rows, (std::vector<NmsRow>{{0, 0, 0.5f}, {1, 1, 0.7f}}));
  EXPECT_EQ(small.summary.dropped, 4u);
  limit.max_output_boxes = 0;
  EXPECT_EQ(run_nms(c, limit).summary.dropped, 6u);
}

TEST(RotatedNms, NonFiniteBoxesNeitherSuppressNorAreSuppressed) {
  NmsCase c;
  c.add(0, 0, 1, 1, 0, {0.5f});
  c.add(std::nanf(""), 0, 1, 1, 0, {0.6f});
  c.add(0, 0, INFINITY, 1, 0, {0.4f});
  c.add(0.01f, 0, 1, 1, 0, {0.3f});  // suppressed by 0 only
  EXPECT_EQ(candidates(run_nms(c)), (std::vector<uint32_t>{1, 0, 2}));
}

NmsCase random_scene(uint32_t m, uint32_t num_classes, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0, 1);
  NmsCase c;
  c.num_classes = num_classes;
  // Candidates cluster around objects, as a detector's do, with some spread over the room.
  std::vector<std::array<float, 5>> objects(m / 20 + 1);
  for (auto& o : objects) o = {u(rng) * 8, u(rng) * 8, 0.3f + 1.5f * u(rng), 0.3f + 1.5f * u(rng), 6.3f * u(rng)};
  for (uint32_t i = 0; i < m; ++i) {
    const auto& o = objects[rng() % objects.size()];
    std::vector<float> s(num_classes);
    for (float& v : s) v = u(rng) < 0.4f ? 0.0f : std::round(u(rng) * 64) / 64;  // ties happen
    c.add(o[0] + 0.3f * (u(rng) - 0.5f), o[1] + 0.3f * (u(rng) - 0.5f), o[2] * (0.7f + 0.6f * u(rng)),
          o[3] * (0.7f + 0.6f * u(rng)), o[4] + 0.5f * (u(rng) - 0.5f), s);
  }
  return c;
}

TEST(RotatedNms, MatchesTheDirectPerClassDefinitionOnRandomScenes) {
  for (uint32_t seed : {1u, 2u, 3u}) {
    const NmsCase c = random_scene(400, 7, seed);
    const NmsRun r = run_nms(c);
    ASSERT_TRUE(r.status.is_ok()) << r.status.message();
    EXPECT_FALSE(r.summary.pair_capacity_exceeded);
    EXPECT_GT(r.summary.overlap_pairs, 100u);
    EXPECT_EQ(r.rows, brute_force_nms(c)) << "seed " << seed;
  }
}

TEST(RotatedNms, TooFewPairSlotsFallBackToTheSameAnswer) {
  const NmsCase c = random_scene(400, 7, 4);
  const NmsRun full = run_nms(c);
  for (uint64_t slots : {0ull, 50ull}) {
    const NmsRun r = run_nms(c, {}, slots);
    EXPECT_TRUE(r.summary.pair_capacity_exceeded);
    EXPECT_EQ(r.rows, full.rows);
  }
}

TEST(RotatedNms, AllocatesNothingPerCall) {
  if (!alloc::hooks_installed()) GTEST_SKIP() << "allocation hooks not linked";
  alloc::register_project_thread();
  const NmsCase c = random_scene(1000, 40, 5);
  const auto capacity = perception::NmsCapacity{1000, 40, 200000};
  std::vector<std::byte> memory(perception::rotated_nms_workspace_bytes(capacity));
  std::vector<float> boxes(40000 * 9), scores(40000);
  std::vector<uint32_t> labels(40000), rows(40000);
  NmsOptions options;
  options.max_output_boxes = 500;  // the limit path too
  const alloc::Counts before = alloc::snapshot();
  for (int i = 0; i < 5; ++i) {
    auto r = perception::rotated_nms({c.boxes, c.scores, 40}, options, {capacity, memory},
                                     {boxes, labels, scores, rows});
    ASSERT_TRUE(r.has_value());
    EXPECT_GT(r->dropped, 0u);
  }
  EXPECT_EQ(alloc::difference(alloc::snapshot(), before).project(), 0u);
}

TEST(RotatedNms, NoCandidatesOrNoClassesGiveAnEmptyAnswer) {
  NmsCase none;
  EXPECT_TRUE(run_nms(none).status.is_ok());
  EXPECT_TRUE(run_nms(none).rows.empty());
  NmsCase classless;
  classless.num_classes = 0;
  classless.add(0, 0, 1, 1, 0, {});
  const NmsRun r = run_nms(classless);
  EXPECT_TRUE(r.status.is_ok()) << r.status.message();
  EXPECT_EQ(r.summary.active_candidates, 0u);
}

TEST(RotatedNms, RefusesInconsistentArguments) {
  const NmsCase c = random_scene(50, 3, 6);
  auto capacity = perception::nms_worst_case_capacity(50, 3);
  std::vector<std::byte> memory(perception::rotated_nms_workspace_bytes(capacity));
  std::vector<float> boxes(150 * 9), scores(150);
  std::vector<uint32_t> labels(150);
  const perception::NmsOutput out{boxes, labels, scores, {}};
  auto call = [&](const perception::NmsCandidates& in, const NmsOptions& o, const perception::NmsWorkspace& w,
                  const perception::NmsOutput& x) { return perception::rotated_nms(in, o, w, x).status().code(); };
  EXPECT_TRUE(perception::rotated_nms({c.boxes, c.scores, 3}, {}, {capacity, memory}, out).has_value());
  EXPECT_EQ(call({c.boxes, c.scores, 4}, {}, {capacity, memory}, out), StatusCode::kInvalidArgument);
  EXPECT_EQ(call({std::span(c.boxes).first(40), c.scores, 3}, {}, {capacity, memory}, out),
            StatusCode::kInvalidArgument);
  NmsOptions nan_thr;
  nan_thr.iou_thr = std::nan("");
  EXPECT_EQ(call({c.boxes, c.scores, 3}, nan_thr, {capacity, memory}, out), StatusCode::kInvalidArgument);
  EXPECT_EQ(call({c.boxes, c.scores, 3}, {}, {capacity, std::span(memory).first(memory.size() - 1)}, out),
            StatusCode::kCapacityExceeded);
  const auto smaller = perception::nms_worst_case_capacity(49, 3);
  EXPECT_EQ(call({c.boxes, c.scores, 3}, {}, {smaller, memory}, out), StatusCode::kCapacityExceeded);
  EXPECT_EQ(call({c.boxes, c.scores, 3}, {}, {capacity, memory}, {boxes, labels, std::span(scores).first(3), {}}),
            StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace ep::test
