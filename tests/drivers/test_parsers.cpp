// Parsers of the small text formats and the URI: good input, and every kind of bad input gets
// a clear error (never a crash).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <iterator>

#include "drivers/drivers_test_support.h"
#include "embodied/drivers/align/axis_alignment.h"
#include "embodied/drivers/pose/matrix_list_pose_source.h"
#include "embodied/drivers/pose/pose_validation.h"
#include "embodied/drivers/pose/trajectory_writer.h"
#include "embodied/drivers/pose/tum_trajectory.h"
#include "embodied/drivers/recorded/layouts.h"
#include "embodied/drivers/recorded/manifest.h"
#include "embodied/drivers/recorded/matrix_text.h"
#include "embodied/drivers/source_factory.h"
#include "embodied/drivers/source_uri.h"

namespace ep::drivers {
namespace {

TEST(Intrinsics, ReadsSpaceAndTabSeparated3x3And4x4) {
  auto k = parse_intrinsics_text("585 0 320\n0 585 240\n0 0 1\n", "k");
  ASSERT_TRUE(k.has_value()) << k.status().message();
  EXPECT_EQ((*k)(0, 0), 585);
  EXPECT_EQ((*k)(1, 2), 240);
  EXPECT_EQ((*k)(3, 3), 1);
  auto t = parse_intrinsics_text("570.342205\t0\t320\n0\t570.342205\t240\n0\t0\t1\n", "k");
  ASSERT_TRUE(t.has_value());
  EXPECT_DOUBLE_EQ((*t)(1, 1), 570.342205);
  auto four = parse_intrinsics_text("500 0 320 0\r\n0 500 240 0\r\n0 0 1 0\r\n0 0 0 1\r\n", "k");
  ASSERT_TRUE(four.has_value()) << four.status().message();
}

TEST(Intrinsics, RejectsMalformed) {
  for (const char* bad : {"", "585 0 320\n0 585 240\n", "585 0 320\n0 585 240\n0 0 1\n1\n", "a b c\n0 1 2\n0 0 1\n",
                          "-1 0 320\n0 585 240\n0 0 1\n", "585 0 320\n0 585 240\n0 0 2\n", "nan 0 0\n0 1 0\n0 0 1\n",
                          "585 0 320 0\n0 585 240 0\n0 0 1 0\n0 0 1 1\n", "1e999 0 0\n0 1 0\n0 0 1\n"}) {
    auto k = parse_intrinsics_text(bad, "camera-intrinsics.txt");
    EXPECT_FALSE(k.has_value()) << bad;
    if (!k.has_value()) {
      EXPECT_NE(std::string(k.status().message()).find("camera-intrinsics.txt"), std::string::npos);
    }
  }
}

TEST(TumTrajectory, ParsesAndInterpolates) {
  const char* text =
      "# ground truth\n"
      "1.0 0 0 0 0 0 0 1\n"
      "2.0 1 2 3 0 0 0.7071067811865476 0.7071067811865476\n";
  auto t = parse_tum_trajectory(text, "gt");
  ASSERT_TRUE(t.has_value()) << t.status().message();
  ASSERT_EQ(t->size(), 2u);
  auto mid = interpolate_tum(*t, 1.5);
  ASSERT_TRUE(mid.has_value());
  EXPECT_NEAR((*mid)(0, 3), 0.5, 1e-12);
  EXPECT_NEAR((*mid)(2, 3), 1.5, 1e-12);
  // Halfway between identity and 90 degrees about z is 45 degrees about z.
  const Eigen::AngleAxisd aa(Eigen::Matrix3d((*mid).topLeftCorner<3, 3>()));
  EXPECT_NEAR(aa.angle(), M_PI / 4, 1e-9);
  EXPECT_NEAR(aa.axis().z(), 1.0, 1e-9);
  EXPECT_TRUE(interpolate_tum(*t, 1.0).has_value());
  EXPECT_EQ(interpolate_tum(*t, 0.5).status().code(), StatusCode::kNotFound);
  EXPECT_EQ(interpolate_tum(*t, 2.5).status().code(), StatusCode::kNotFound);
  EXPECT_EQ(interpolate_tum(*t, 1.5, 1e-6, 0.5).status().code(), StatusCode::kNotFound);  // 1 s gap
}

TEST(TumTrajectory, RejectsMalformedLines) {
  for (const char* bad : {"1 0 0 0 0 0 0\n", "1 0 0 0 0 0 0 1 9\n", "1 0 0 0 0 0 0 0\n", "1 0 0 0 0 0 0 5\n",
                          "x 0 0 0 0 0 0 1\n", "2 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n", "1 nan 0 0 0 0 0 1\n", ""}) {
    auto t = parse_tum_trajectory(bad, "traj.txt");
    EXPECT_FALSE(t.has_value()) << bad;
    if (!t.has_value()) {
      EXPECT_NE(std::string(t.status().message()).find("traj.txt"), std::string::npos);
    }
  }
  TumParseOptions demo;
  demo.skip_first_line = true;
  EXPECT_TRUE(parse_tum_trajectory("timestamp x y z qx qy qz qw\n0 0 0 0 0 0 0 1\n", "poses", demo).has_value());
}

// A written line reads back as the same pose: what --trajectory-out writes, the TUM parser and
// the evaluator read.
TEST(TumTrajectory, WrittenLinesReadBack) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = Eigen::AngleAxisd(2.5, Eigen::Vector3d(1, -2, 0.5).normalized()).toRotationMatrix();
  m.topRightCorner<3, 1>() = Eigen::Vector3d(-1.25, 0.5, 3.0);
  char line[160];
  const size_t n = format_tum_line(1305031102.175304, m, line);
  ASSERT_GT(n, 0u);
  EXPECT_EQ(line[n - 1], '\n');
  TumPose p;
  ASSERT_TRUE(parse_tum_line(std::string_view(line, n - 1), "line", 1, &p).is_ok());
  EXPECT_NEAR(p.timestamp, 1305031102.175304, 1e-6);
  EXPECT_TRUE(tum_to_matrix(p).isApprox(m, 1e-8));
  EXPECT_GE(p.rotation.w(), 0.0);
  char small[16];
  EXPECT_EQ(format_tum_line(0, m, small), 0u);
}

TEST(TrajectoryWriter, WritesPosesAndCommentsForFramesWithout) {
  test::TempDir dir("trajectory");
  TrajectoryWriter w;
  ASSERT_TRUE(w.open(dir / "t.txt").is_ok());
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  for (int i = 0; i < 3; ++i) {
    m(0, 3) = 0.1 * i;
    if (i == 1) {
      ASSERT_TRUE(w.write_missing(1, 1 / 30.0, "tracking lost:\nno depth").is_ok());
    } else {
      ASSERT_TRUE(w.write_pose(i / 30.0, m).is_ok());
    }
  }
  EXPECT_EQ(w.poses(), 2u);
  ASSERT_TRUE(w.close().is_ok());
  std::ifstream f(dir / "t.txt");
  const std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  auto poses = parse_tum_trajectory(text, "t.txt");
  ASSERT_TRUE(poses.has_value()) << poses.status().message();
  ASSERT_EQ(poses->size(), 2u);
  EXPECT_NEAR((*poses)[1].position.x(), 0.2, 1e-9);
  EXPECT_NE(text.find("# frame 1 at 0.033333: no pose (tracking lost: no depth)\n"), std::string::npos);
  EXPECT_FALSE(w.open(dir / "missing-dir/t.txt").is_ok());
}

TEST(PoseValidation, AcceptsRigidRejectsOthers) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  m(0, 3) = 4;
  EXPECT_TRUE(validate_pose(m, "p").is_ok());
  Eigen::Matrix4d scaled = m;
  scaled.topLeftCorner<3, 3>() *= 1.01;
  EXPECT_EQ(validate_pose(scaled, "p").code(), StatusCode::kInvalidArgument);
  Eigen::Matrix4d mirrored = m;
  mirrored.col(0) *= -1;
  const Status s = validate_pose(mirrored, "frame 3 pose");
  EXPECT_FALSE(s.is_ok());
  EXPECT_NE(std::string(s.message()).find("determinant"), std::string::npos) << s.message();
  Eigen::Matrix4d nan = m;
  nan(1, 2) = NAN;
  EXPECT_FALSE(validate_pose(nan, "p").is_ok());
  Eigen::Matrix4d row = m;
  row(3, 0) = 0.5;
  EXPECT_FALSE(validate_pose(row, "p").is_ok());
  Eigen::Matrix4d tiny = m;
  tiny(0, 1) += 5e-4;  // within the 1e-3 tolerance
  EXPECT_TRUE(validate_pose(tiny, "p").is_ok());
}

TEST(MatrixList, ParsesConsecutiveMatrices) {
  auto m = parse_matrix_list("1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n\n1 0 0 5\n0 1 0 0\n0 0 1 0\n0 0 0 1\n", "m");
  ASSERT_TRUE(m.has_value());
  ASSERT_EQ(m->size(), 2u);
  EXPECT_EQ((*m)[1](0, 3), 5);
  EXPECT_FALSE(parse_matrix_list("1 0 0 0\n0 1 0 0\n", "m").has_value());
  EXPECT_FALSE(parse_matrix_list("1 0 0\n", "m").has_value());
}

TEST(SourceUri, ParsesSchemePathAndOptions) {
  auto u = parse_source_uri("v4l2:/dev/video2?depth=/dev/video0&fps=30");
  ASSERT_TRUE(u.has_value());
  EXPECT_EQ(u->scheme, "v4l2");
  EXPECT_EQ(u->path, "/dev/video2");
  ASSERT_NE(u->param("depth"), nullptr);
  EXPECT_EQ(*u->param("depth"), "/dev/video0");
  EXPECT_EQ(*u->int_param("fps", 0, 1, 100), 30);
  EXPECT_FALSE(u->int_param("depth", 0, 1, 100).has_value());
  EXPECT_FALSE(u->check_keys({"depth"}).is_ok());
  EXPECT_TRUE(u->check_keys({"depth", "fps"}).is_ok());
  auto s = parse_source_uri("synthetic:");
  ASSERT_TRUE(s.has_value());
  EXPECT_EQ(s->path, "");
  EXPECT_FALSE(parse_source_uri("nocolon").has_value());
  EXPECT_FALSE(parse_source_uri(":x").has_value());
  EXPECT_FALSE(parse_source_uri("Frames:x").has_value());
  EXPECT_FALSE(parse_source_uri("a:b?x=1&x=2").has_value());
  EXPECT_FALSE(parse_source_uri("a:b?=1").has_value());
}

TEST(SourceFactory, MakesEachSchemeAndRejectsUnknownOnes) {
  for (const char* uri : {"synthetic:", "synthetic:?frames=5&width=64&height=48", "frames:/nonexistent",
                          "v4l2:/dev/video0?depth=/dev/video1", "openni2:", "libcamera:"}) {
    auto s = make_frame_source(uri);
    if (std::string(uri).rfind("frames:", 0) == 0) {
      EXPECT_EQ(s.status().code(), StatusCode::kNotFound) << s.status().message();
    } else {
      EXPECT_TRUE(s.has_value()) << uri << ": " << s.status().message();
    }
  }
  EXPECT_EQ(make_frame_source("webcam:0").status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(make_frame_source("synthetic:?colour=1").status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(make_frame_source("synthetic:?frames=0").status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(make_frame_source("v4l2:?depth=/dev/video0").status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(make_frame_source("v4l2:/dev/video0?format=Z16").status().code(), StatusCode::kInvalidArgument);
  auto fixed = make_pose_source("fixed:1,2,3,0,0,0,1");
  ASSERT_TRUE(fixed.has_value()) << fixed.status().message();
  ASSERT_TRUE((*fixed)->open().is_ok());
  auto p = (*fixed)->pose_at(0, 0, std::chrono::milliseconds(0));
  ASSERT_TRUE(p.has_value());
  EXPECT_EQ(p->cam2global(1, 3), 2);
  EXPECT_FALSE(make_pose_source("fixed:1,2").has_value());
  auto bad_fixed = make_pose_source("fixed:2,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1");
  ASSERT_TRUE(bad_fixed.has_value());
  EXPECT_FALSE((*bad_fixed)->open().is_ok());  // not rigid
  EXPECT_FALSE(make_pose_source("gps:x").has_value());
  EXPECT_FALSE(make_pose_source("tum:x?convention=sideways").has_value());
}

TEST(AxisAlignOption, ParsesModes) {
  EXPECT_EQ(parse_axis_align_option("identity")->mode, AxisAlignOption::Mode::kIdentity);
  EXPECT_EQ(parse_axis_align_option("source")->mode, AxisAlignOption::Mode::kFromSource);
  auto m = parse_axis_align_option("1 0 0 1 0 1 0 2 0 0 1 3 0 0 0 1");
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(m->matrix(2, 3), 3);
  EXPECT_FALSE(parse_axis_align_option("/nonexistent/a.txt").has_value());
  EXPECT_EQ(parse_up_option("-y")->up, Eigen::Vector3d(0, -1, 0));
  EXPECT_EQ(parse_up_option("z")->up, Eigen::Vector3d(0, 0, 1));
  EXPECT_FALSE(parse_up_option("w").has_value());
  EXPECT_FALSE(parse_up_option("0,0,0").has_value());
}

TEST(UpRotation, TakesUpToZAndHandlesParallelCases) {
  const Eigen::Vector3d g(-0.00887, 0.90443, 0.42654);
  auto r = up_rotation(g);
  ASSERT_TRUE(r.has_value());
  const Eigen::Vector3d up = -g.normalized();
  EXPECT_LT((*r * up - Eigen::Vector3d::UnitZ()).norm(), 1e-12);
  EXPECT_LT((*r * r->transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_EQ(*up_rotation(Eigen::Vector3d(0, 0, -1)), Eigen::Matrix3d::Identity());
  EXPECT_EQ(*up_rotation(Eigen::Vector3d(0, 0, 2)), Eigen::Matrix3d(Eigen::Vector3d(1, -1, -1).asDiagonal()));
  EXPECT_FALSE(up_rotation(Eigen::Vector3d(0, 0, 0)).has_value());
}

TEST(TumList, AssociatesNearestWithinTwentyMilliseconds) {
  const std::vector<double> a = {1.000, 1.033, 1.066, 2.000};
  const std::vector<double> b = {1.010, 1.030, 1.070, 1.500};
  const auto pairs = associate_by_time(a, b, 0.02);
  ASSERT_EQ(pairs.size(), 3u);
  EXPECT_EQ(pairs[0], (std::pair<size_t, size_t>(0, 0)));
  EXPECT_EQ(pairs[1], (std::pair<size_t, size_t>(1, 1)));
  EXPECT_EQ(pairs[2], (std::pair<size_t, size_t>(2, 2)));
  EXPECT_FALSE(parse_tum_list("1.0\n", "rgb.txt").has_value());
  EXPECT_TRUE(parse_tum_list("# c\n1.0 rgb/1.png\n", "rgb.txt").has_value());
}

TEST(Manifest, ParsesTheDocumentedExampleAndRejectsBrokenOnes) {
  const char* good = R"({"format": "embodied-scene-manifest", "version": 1, "name": "s",
    "axis_align_matrix": [[1,0,0,1],[0,1,0,0],[0,0,1,0],[0,0,0,1]], "depth_shift": 1000,
    "cam2img": [[585,0,320],[0,585,240],[0,0,1]],
    "views": [{"image": "a.jpg", "depth": "a.png", "cam2global": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]],
               "timestamp": 0.5, "points": "p.npy"},
              {"image": "b.jpg", "depth": "b.png", "cam2global": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]],
               "depth_cam2img": [[500,0,320,0],[0,500,240,0],[0,0,1,0],[0,0,0,1]]}]})";
  auto m = parse_manifest(good, "/base", "scene.json");
  ASSERT_TRUE(m.has_value()) << m.status().message();
  EXPECT_EQ(m->name, "s");
  ASSERT_EQ(m->views.size(), 2u);
  EXPECT_EQ(m->views[0].colour_path, "/base/a.jpg");
  EXPECT_EQ(m->views[0].points_path, "/base/p.npy");
  EXPECT_EQ(m->views[0].depth_cam2img(0, 0), 585);  // defaults to cam2img
  EXPECT_EQ(m->views[1].depth_cam2img(0, 0), 500);
  EXPECT_EQ((*m->axis_align)(0, 3), 1);
  const char* bad[] = {
      "", "[]", "{", R"({"format": "x", "version": 1})",
      R"({"format": "embodied-scene-manifest", "version": 2, "depth_shift": 1000, "views": []})",
      R"({"format": "embodied-scene-manifest", "version": 1, "views": []})",
      R"({"format": "embodied-scene-manifest", "version": 1, "depth_shift": 1000, "views": []})",
      R"({"format": "embodied-scene-manifest", "version": 1, "depth_shift": -5, "views": [{}]})",
      R"({"format": "embodied-scene-manifest", "version": 1, "depth_shift": 1000, "views": [{"image": "a", "depth": "b"}]})",
      R"({"format": "embodied-scene-manifest", "version": 1, "depth_shift": 1000, "cam2img": [[1,0,0],[0,1,0],[0,0,1]],
          "views": [{"image": "a", "depth": "b", "cam2global": [[1,0,0],[0,1,0],[0,0,1]]}]})",
      R"({"format": "embodied-scene-manifest", "version": 1, "depth_shift": 1000, "cam2img": [[1,0,0],[0,1,0],[0,0,1]],
          "views": [{"image": 3, "depth": "b", "cam2global": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}]})",
      R"({"format": "embodied-scene-manifest", "version": 1, "depth_shift": 1000, "cam2img": [[1,0,0],[0,1,0],[0,0,1]],
          "views": [{"image": "a", "depth": "b", "timestamp": 2, "cam2global": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]},
                    {"image": "a", "depth": "b", "timestamp": 1, "cam2global": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}]})",
  };
  for (const char* b : bad) {
    auto r = parse_manifest(b, ".", "bad.json");
    EXPECT_FALSE(r.has_value()) << b;
    if (!r.has_value()) {
      EXPECT_NE(std::string(r.status().message()).find("bad.json"), std::string::npos) << r.status().message();
    }
  }
}

}  // namespace
}  // namespace ep::drivers
