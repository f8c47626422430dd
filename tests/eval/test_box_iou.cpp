#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include "embodied/eval/box_iou.h"

namespace ep::eval {
namespace {

constexpr double kPi = std::numbers::pi;

Box9 box(Vec3 c, Vec3 s, Vec3 e = {0, 0, 0}) { return Box9{c, s, e}; }

double iou(const Box9& a, const Box9& b) {
  auto v = box_iou(a, b);
  EXPECT_TRUE(v.has_value()) << v.status().message();
  return v.has_value() ? *v : -1;
}

TEST(Box9, CornersFollowTheOfficialOrderAndZxyConvention) {
  const auto c = box_corners(box({0, 0, 0}, {2, 4, 6}));
  EXPECT_DOUBLE_EQ(c[0][0], -1);  // 000
  EXPECT_DOUBLE_EQ(c[0][1], -2);
  EXPECT_DOUBLE_EQ(c[0][2], -3);
  EXPECT_DOUBLE_EQ(c[2][1], 2);  // 011
  EXPECT_DOUBLE_EQ(c[2][2], 3);
  EXPECT_DOUBLE_EQ(c[7][0], 1);  // 110
  EXPECT_DOUBLE_EQ(c[7][1], 2);
  EXPECT_DOUBLE_EQ(c[7][2], -3);
  // Rz(90°): local (-1, -2, -3) -> (2, -1, -3).
  const auto r = box_corners(box({10, 0, 0}, {2, 4, 6}, {kPi / 2, 0, 0}));
  EXPECT_NEAR(r[0][0], 12, 1e-12);
  EXPECT_NEAR(r[0][1], -1, 1e-12);
  EXPECT_NEAR(r[0][2], -3, 1e-12);
  // R = Rz(a) Rx(b) Ry(g): with a = b = 90°, local x -> world y, local y -> world z, local z -> world x.
  const Mat3 m = rotation_zxy({kPi / 2, kPi / 2, 0});
  EXPECT_NEAR(m[1][0], 1, 1e-12);
  EXPECT_NEAR(m[2][1], 1, 1e-12);
  EXPECT_NEAR(m[0][2], 1, 1e-12);
}

TEST(BoxIou, AxisAlignedPartialOverlap) {
  EXPECT_NEAR(iou(box({1, 1, 1}, {2, 2, 2}), box({2, 1, 1}, {2, 2, 2})), 4.0 / 12.0, 1e-12);
  // x overlap 0.75 of a 2x3x4 box and a unit cube: 0.75 / (24 + 1 - 0.75).
  EXPECT_NEAR(iou(box({0, 0, 0}, {2, 3, 4}), box({0.75, 0, 0}, {1, 1, 1})), 0.75 / 24.25, 1e-12);
  EXPECT_NEAR(*intersection_volume(box({0, 0, 0}, {2, 3, 4}), box({0.75, 0, 0}, {1, 1, 1})), 0.75, 1e-12);
}

TEST(BoxIou, QuarterTurnAboutZEqualsTheSwappedSizeBox) {
  EXPECT_NEAR(iou(box({1, 2, 3}, {1, 2, 3}, {kPi / 2, 0, 0}), box({1, 2, 3}, {2, 1, 3})), 1.0, 1e-12);
  EXPECT_NEAR(iou(box({1, 2, 3}, {1, 2, 3}, {-kPi / 2, 0, 0}), box({1, 2, 3}, {2, 1, 3})), 1.0, 1e-12);
  EXPECT_NEAR(iou(box({1, 2, 3}, {1, 2, 3}), box({1, 2, 3}, {2, 1, 3})), 3.0 / 9.0, 1e-12);  // unturned: 1x1x3 shared
}

TEST(BoxIou, TheEulerOrderIsZThenXThenY) {
  // Local (x, y, z) extents (1, 2, 3) land on world (3, 1, 2) under Rz(90°) Rx(90°).
  EXPECT_NEAR(iou(box({0, 0, 0}, {1, 2, 3}, {kPi / 2, kPi / 2, 0}), box({0, 0, 0}, {3, 1, 2})), 1.0, 1e-12);
  // The other order, Rx then Rz, would give (2, 3, 1) instead.
  EXPECT_LT(iou(box({0, 0, 0}, {1, 2, 3}, {kPi / 2, kPi / 2, 0}), box({0, 0, 0}, {2, 3, 1})), 0.5);
  // Ry(90°) alone swaps x and z.
  EXPECT_NEAR(iou(box({0, 0, 0}, {1, 2, 3}, {0, 0, kPi / 2}), box({0, 0, 0}, {3, 2, 1})), 1.0, 1e-12);
}

TEST(BoxIou, CubesTurned45DegreesOverlapInARegularOctagon) {
  // Unit square against itself turned 45°: octagon of area 2(√2 - 1), so IoU = 1/√2.
  const Box9 cube = box({0, 0, 0}, {1, 1, 1});
  for (const Vec3& e : {Vec3{kPi / 4, 0, 0}, Vec3{0, kPi / 4, 0}, Vec3{0, 0, kPi / 4}}) {
    EXPECT_NEAR(iou(cube, box({0, 0, 0}, {1, 1, 1}, e)), 1.0 / std::sqrt(2.0), 1e-12);
    EXPECT_NEAR(*intersection_volume(cube, box({0, 0, 0}, {1, 1, 1}, e)), 2 * (std::sqrt(2.0) - 1), 1e-12);
  }
}

TEST(BoxIou, TwoBoxesTurned45DegreesShiftedAlongTheirOwnAxis) {
  // Both turned 45°, the second moved half a side along their common x axis: 0.5 / 1.5.
  const double h = 0.5 / std::sqrt(2.0);
  EXPECT_NEAR(iou(box({0, 0, 0}, {1, 1, 1}, {kPi / 4, 0, 0}), box({h, h, 0}, {1, 1, 1}, {kPi / 4, 0, 0})), 1.0 / 3.0,
              1e-12);
}

TEST(BoxIou, ContainmentIsTheVolumeRatio) {
  EXPECT_NEAR(iou(box({0, 0, 0}, {4, 4, 4}), box({0.2, -0.3, 0.1}, {1, 1, 1}, {0.3, 0.2, 0.1})), 1.0 / 64.0, 1e-12);
  EXPECT_NEAR(iou(box({0.2, -0.3, 0.1}, {1, 1, 1}, {0.3, 0.2, 0.1}), box({0, 0, 0}, {4, 4, 4})), 1.0 / 64.0, 1e-12);
}

TEST(BoxIou, DisjointAndTouchingBoxesGiveZero) {
  EXPECT_EQ(iou(box({0, 0, 0}, {1, 1, 1}), box({5, 0, 0}, {1, 1, 1})), 0.0);
  EXPECT_EQ(iou(box({0.5, 0.5, 0.5}, {1, 1, 1}), box({1.5, 0.5, 0.5}, {1, 1, 1})), 0.0);  // shared face
  EXPECT_EQ(iou(box({0, 0, 0}, {1, 1, 1}), box({1, 1, 0}, {1, 1, 1})), 0.0);              // shared edge
  EXPECT_EQ(iou(box({0, 0, 0}, {1, 1, 1}), box({1, 1, 1}, {1, 1, 1})), 0.0);              // shared corner
  // Turned 30° and moved by exactly one side along its own x axis: touching, not overlapping.
  const double a = kPi / 6;
  EXPECT_NEAR(iou(box({0, 0, 0}, {1, 2, 1}, {a, 0, 0}), box({std::cos(a), std::sin(a), 0}, {1, 2, 1}, {a, 0, 0})),
              0.0, 1e-12);
}

TEST(BoxIou, IdenticalBoxesGiveOne) {
  const Box9 b = box({1.5, -2, 0.7}, {0.4, 1.3, 2.2}, {0.7, -0.4, 1.1});
  EXPECT_NEAR(iou(b, b), 1.0, 1e-12);
}

TEST(BoxIou, DegenerateBoxesGiveZeroNotNan) {
  EXPECT_EQ(iou(box({0, 0, 0}, {0, 1, 1}), box({0, 0, 0}, {1, 1, 1})), 0.0);
  EXPECT_EQ(iou(box({0, 0, 0}, {0, 0, 0}), box({0, 0, 0}, {0, 0, 0})), 0.0);
}

TEST(BoxIou, RefusesNonFiniteValuesAndNegativeSizes) {
  auto nan = box_iou(box({std::nan(""), 0, 0}, {1, 1, 1}), box({0, 0, 0}, {1, 1, 1}));
  ASSERT_FALSE(nan.has_value());
  EXPECT_EQ(nan.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(nan.status().message()).find("box A"), std::string::npos);
  auto neg = box_iou(box({0, 0, 0}, {1, 1, 1}), box({0, 0, 0}, {1, -1, 1}));
  ASSERT_FALSE(neg.has_value());
  EXPECT_NE(std::string(neg.status().message()).find("box B: size[1] = -1 is negative"), std::string::npos)
      << neg.status().message();
}

TEST(BoxIou, IsSymmetricInvariantToAWorldYawAndMatchesMonteCarlo) {
  std::mt19937 rng(12345);
  std::uniform_real_distribution<double> u(-1, 1), s(0.3, 2.0), ang(-kPi, kPi);
  int overlapping = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const Box9 a = box({u(rng), u(rng), u(rng)}, {s(rng), s(rng), s(rng)}, {ang(rng), ang(rng), ang(rng)});
    const Box9 b = box({u(rng), u(rng), u(rng)}, {s(rng), s(rng), s(rng)}, {ang(rng), ang(rng), ang(rng)});
    const double ab = iou(a, b);
    EXPECT_NEAR(ab, iou(b, a), 1e-10);
    // Turning the world about z adds to alpha and turns the centres.
    const double t = ang(rng), ct = std::cos(t), st = std::sin(t);
    auto turn = [&](Box9 x) {
      x.center = {ct * x.center[0] - st * x.center[1], st * x.center[0] + ct * x.center[1], x.center[2] + 3};
      x.euler_zxy[0] += t;
      return x;
    };
    EXPECT_NEAR(ab, iou(turn(a), turn(b)), 1e-10);
    // Monte Carlo: the share of points of A that fall in B, times |A|.
    const double inter = *intersection_volume(a, b);
    if (inter <= 0) continue;
    ++overlapping;
    const Mat3 ra = rotation_zxy(a.euler_zxy), rb = rotation_zxy(b.euler_zxy);
    std::uniform_real_distribution<double> half(-0.5, 0.5);
    const int n = 100000;
    int inside = 0;
    for (int i = 0; i < n; ++i) {
      const Vec3 l = {half(rng) * a.size[0], half(rng) * a.size[1], half(rng) * a.size[2]};
      Vec3 p;
      for (int k = 0; k < 3; ++k) p[k] = a.center[k] + ra[k][0] * l[0] + ra[k][1] * l[1] + ra[k][2] * l[2];
      bool in = true;
      for (int k = 0; k < 3 && in; ++k) {
        const double local = rb[0][k] * (p[0] - b.center[0]) + rb[1][k] * (p[1] - b.center[1]) + rb[2][k] * (p[2] - b.center[2]);
        in = std::fabs(local) <= 0.5 * b.size[k];
      }
      inside += in;
    }
    const double va = box_volume(a), share = static_cast<double>(inside) / n;
    const double sigma = va * std::sqrt(std::max(share, 1e-5) * (1 - share) / n);
    EXPECT_NEAR(inter, va * share, 5 * sigma + 1e-9) << "trial " << trial;
  }
  EXPECT_GT(overlapping, 10);
}

}  // namespace
}  // namespace ep::eval
