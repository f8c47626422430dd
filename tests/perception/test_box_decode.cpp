#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <numbers>

#include "embodied/perception/box_decode.h"

namespace ep::perception {
namespace {

constexpr double kPi = std::numbers::pi;
using Box = std::array<float, kBoxDims>;
using Pred = std::array<float, kBboxPredDims>;

Box decode(std::array<float, 3> anchor, const Pred& pred) {
  Box box{};
  decode_box(anchor, pred, box);
  return box;
}

Pred pred(std::array<float, 6> d, std::array<float, 3> x_raw, std::array<float, 3> y_raw) {
  return {d[0], d[1], d[2], d[3], d[4], d[5], x_raw[0], x_raw[1], x_raw[2], y_raw[0], y_raw[1], y_raw[2]};
}

void expect_box_near(const Box& got, const std::array<double, 9>& want, double tol) {
  for (size_t k = 0; k < kBoxDims; ++k) EXPECT_NEAR(got[k], want[k], tol) << "column " << k;
}

// Rz(a) Rx(b) Ry(g) in double, written out from the elementary rotations.
std::array<std::array<double, 3>, 3> rotation(double a, double b, double g) {
  const double ca = std::cos(a), sa = std::sin(a), cb = std::cos(b), sb = std::sin(b);
  const double cg = std::cos(g), sg = std::sin(g);
  return {{{ca * cg - sa * sb * sg, -sa * cb, ca * sg + sa * sb * cg},
           {sa * cg + ca * sb * sg, ca * cb, sa * sg - ca * sb * cg},
           {-cb * sg, sb, cb * cg}}};
}

TEST(BoxDecode, FaceDistanceIsExpOfTheScaledRawClampedAtOneMillimetre) {
  EXPECT_FLOAT_EQ(face_distance(2.0f, 0.5f), std::exp(1.0f));
  EXPECT_FLOAT_EQ(face_distance(1.0f, -10.0f), 1e-3f);  // exp(-10) = 4.5e-5 is clamped
  EXPECT_FLOAT_EQ(face_distance(0.5f, 0.0f), 1.0f);
  EXPECT_TRUE(std::isnan(face_distance(1.0f, std::nanf(""))));
}

TEST(BoxDecode, IdentityRotationShiftsByHalfTheDistanceDifferences) {
  // d = (0.5, 1.5, 1, 1, 0.2, 0.4): the centre moves +0.5 in x and +0.1 in z.
  const Box b = decode({0.08f, 0.16f, 0.24f}, pred({0.5f, 1.5f, 1, 1, 0.2f, 0.4f}, {1, 0, 0}, {0, 1, 0}));
  expect_box_near(b, {0.58, 0.16, 0.34, 2.0, 2.0, 0.6, 0, 0, 0}, 1e-6);
}

TEST(BoxDecode, NinetyDegreeYawTurnsTheLocalXShiftIntoWorldY) {
  // Local x = world y, local y = world -x: x_raw = (0, 1, 0), y_raw = (-1, 0, 0).
  const Box b = decode({1, 2, 3}, pred({0, 2, 1, 1, 1, 1}, {0, 1, 0}, {-1, 0, 0}));
  expect_box_near(b, {1, 3, 3, 2, 2, 2, kPi / 2, 0, 0}, 1e-6);
}

TEST(BoxDecode, PitchAboutXMovesTheLocalZShiftIntoMinusY) {
  // R = Rx(0.4): y = (0, cos, sin), z = (0, -sin, cos). s = (0, 0, 0.5).
  const float c = std::cos(0.4f), s = std::sin(0.4f);
  const Box b = decode({1, 1, 1}, pred({1, 1, 1, 1, 0.5f, 1.5f}, {2, 0, 0}, {0, 3 * c, 3 * s}));
  expect_box_near(b, {1, 1 - 0.5 * std::sin(0.4), 1 + 0.5 * std::cos(0.4), 2, 2, 2, 0, 0.4, 0}, 2e-6);
}

TEST(BoxDecode, YIsThePrimaryAxisAndTheCentreUsesTheEulerRotation) {
  const double a = 2.5, b = -0.7, g = 1.2;
  const auto r = rotation(a, b, g);
  // x_raw leans along y: y-primary Gram-Schmidt removes that, so the angles stay (a, b, g).
  std::array<float, 3> x_raw, y_raw;
  for (int i = 0; i < 3; ++i) {
    x_raw[i] = float(2.0 * r[i][0] + 0.8 * r[i][1]);
    y_raw[i] = float(0.3 * r[i][1]);
  }
  const std::array<double, 6> d = {0.25, 1.0, 0.5, 0.1, 0.3, 0.9};
  const Box box = decode({0.5f, -1.0f, 2.0f}, pred({float(d[0]), float(d[1]), float(d[2]), float(d[3]),
                                                   float(d[4]), float(d[5])}, x_raw, y_raw));
  const double s[3] = {(d[1] - d[0]) / 2, (d[3] - d[2]) / 2, (d[5] - d[4]) / 2};
  const double anchor[3] = {0.5, -1.0, 2.0};
  std::array<double, 9> want{};
  for (int i = 0; i < 3; ++i) want[i] = anchor[i] + r[i][0] * s[0] + r[i][1] * s[1] + r[i][2] * s[2];
  want[3] = d[0] + d[1];
  want[4] = d[2] + d[3];
  want[5] = d[4] + d[5];
  want[6] = a;
  want[7] = b;
  want[8] = g;
  expect_box_near(box, want, 5e-6);
}

TEST(BoxDecode, RotationHelpersRoundTrip) {
  const Vec3f e = {-1.1f, 0.3f, 2.9f};
  const Mat3f m = euler_zxy_to_matrix(e);
  const auto want = rotation(e[0], e[1], e[2]);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(m[i][j], want[i][j], 1e-6) << i << "," << j;
  const Vec3f back = matrix_to_euler_zxy(m);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(back[k], e[k], 2e-6);
  // The 6D columns come back as the matrix's first two columns give them.
  const Mat3f r6 = ortho6d_to_matrix({m[0][0], m[1][0], m[2][0]}, {m[0][1], m[1][1], m[2][1]});
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(r6[i][j], m[i][j], 1e-6);
}

TEST(BoxDecode, DegenerateSixDInputsGiveZeroColumnsAndFiniteBoxes) {
  const std::array<float, 6> d = {0.5f, 1.5f, 0.2f, 0.4f, 1, 3};
  // s = (0.5, 0.1, 1): with zero angles the centre is anchor + s.
  const std::array<double, 9> at_rest = {1.5, 2.1, 4, 2, 0.6, 4, 0, 0, 0};
  // y_raw = 0: y = 0 / (0 + 1e-8) = 0, then z = 0 and x = 0; every angle is atan2(0, 0) or asin(0).
  const Mat3f zero = ortho6d_to_matrix({1, 2, 3}, {0, 0, 0});
  for (const auto& row : zero)
    for (float v : row) EXPECT_EQ(v, 0.0f);
  expect_box_near(decode({1, 2, 3}, pred(d, {1, 2, 3}, {0, 0, 0})), at_rest, 1e-6);
  // x_raw parallel to y_raw: z = 0, x = 0, y = (0, 1, 0); alpha = atan2(-0, 1) = 0.
  const Mat3f parallel = ortho6d_to_matrix({0, 2, 0}, {0, 1, 0});
  EXPECT_EQ(parallel[1][1], 1.0f);
  EXPECT_EQ(parallel[1][0], 0.0f);
  EXPECT_EQ(parallel[1][2], 0.0f);
  expect_box_near(decode({1, 2, 3}, pred(d, {0, 2, 0}, {0, 1, 0})), at_rest, 1e-6);
  // x_raw = 0 behaves the same.
  expect_box_near(decode({1, 2, 3}, pred(d, {0, 0, 0}, {0, 1, 0})), at_rest, 1e-6);
  // A y_raw far below the epsilon is not unit length after normalisation: y = v / (|v| + 1e-8).
  const Mat3f tiny = ortho6d_to_matrix({1, 0, 0}, {0, 1e-9f, 0});
  EXPECT_NEAR(tiny[1][1], 1e-9 / (1e-9 + 1e-8), 1e-6);
  for (float v : decode({1, 2, 3}, pred(d, {1, 0, 0}, {0, 1e-9f, 0}))) EXPECT_TRUE(std::isfinite(v));
}

TEST(BoxDecode, BatchChecksItsSizes) {
  const float anchors[6] = {0, 0, 0, 1, 1, 1};
  float preds[24] = {};
  for (int i = 0; i < 2; ++i) {
    preds[i * 12 + 0] = preds[i * 12 + 1] = 1;
    preds[i * 12 + 6] = 1;   // x_raw = (1, 0, 0)
    preds[i * 12 + 10] = 1;  // y_raw = (0, 1, 0)
  }
  float boxes[18] = {};
  ASSERT_TRUE(decode_boxes(anchors, preds, boxes).is_ok());
  EXPECT_FLOAT_EQ(boxes[9], 1.0f);
  EXPECT_FLOAT_EQ(boxes[12], 2.0f);
  const Status bad = decode_boxes(anchors, std::span<const float>(preds, 12), boxes);
  EXPECT_EQ(bad.code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace ep::perception
