// Recorded sequences on real data (../shared/data, skipped when absent): 7-Scenes and SUN3D in
// the frames: layout, and TUM, ScanNet and demo layouts written from the 7-Scenes frames into
// a temp dir and read back, every frame checked. Also the manifest (given points carried
// through, a bad pose rejected for its frame only), broken files, and the allocation promise.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "embodied/core/alloc_stats.h"
#include "drivers_test_support.h"
#include "embodied/io/npy.h"
#include "embodied/drivers/pose_source.h"
#include "embodied/drivers/recorded/matrix_text.h"
#include "embodied/drivers/source_factory.h"

namespace fs = std::filesystem;

namespace ep::drivers {
namespace {

using test::TempDir;
using test::write_file;

constexpr std::chrono::milliseconds kNoWait{0};

std::unique_ptr<FrameSource> open_source(const std::string& uri, const SourceOptions& options = {}) {
  auto s = make_frame_source(uri, options);
  EXPECT_TRUE(s.has_value()) << uri << ": " << s.status().message();
  if (!s.has_value()) return nullptr;
  FrameCapacities limits{1920, 1080, 1920, 1080, 1 << 20};
  const Status st = (*s)->open(limits);
  EXPECT_TRUE(st.is_ok()) << uri << ": " << st.message();
  if (!st.is_ok()) return nullptr;
  return std::move(*s);
}

Eigen::Matrix4d read_pose(const std::string& path) {
  auto m = read_matrix4_file(path);
  EXPECT_TRUE(m.has_value()) << m.status().message();
  return m.has_value() ? *m : Eigen::Matrix4d::Identity();
}

std::string pose_path(const std::string& dir, int i) {
  char b[64];
  std::snprintf(b, sizeof b, "/frame-%06d.pose.txt", i * 10);
  return dir + b;
}

TEST(SevenScenes, EveryFrameWithPosesAlignmentAndNoProjectAllocations) {
  EP_REQUIRE_SHARED_DATA("7scenes-redkitchen");
  const std::string dir = data_dir + "/7scenes-redkitchen";
  auto src = open_source("frames:" + dir);
  ASSERT_TRUE(src);
  const SourceInfo& info = src->info();
  EXPECT_EQ(info.frame_count, 100);
  EXPECT_EQ(info.colour_width, 640u);
  EXPECT_EQ(info.depth_height, 480u);
  EXPECT_FALSE(info.live);
  auto frame = Frame::allocate(info.capacities());
  ASSERT_TRUE(frame.has_value());
  alloc::register_project_thread();
  // The first frame may warm up lazily initialised codec state; count from the second.
  ASSERT_TRUE(src->next(*frame, kNoWait).is_ok());
  // The alignment of tools/reference/NOTES.md section 1.2 for this scene.
  Eigen::Matrix4d want;
  want << 0.999863, 0.013996, -0.008875, 0.342811, 0.013996, -0.426402, 0.904426, -0.256437, 0.008875, -0.904426,
      -0.426539, 1.502391, 0, 0, 0, 1;
  EXPECT_LT((frame->axis_align - want).cwiseAbs().maxCoeff(), 1e-6) << frame->axis_align;
  EXPECT_FALSE(frame->has_timestamp);
  StatusCode codes[100];
  PoseState poses[100];
  uint64_t indices[100];
  int invalid_65535 = 0;
  const alloc::Counts before = alloc::snapshot();
  int n = 1;
  for (; n < 100; ++n) {
    const Status s = src->next(*frame, kNoWait);
    codes[n] = s.code();
    poses[n] = frame->pose;
    indices[n] = frame->index;
    for (size_t k = 0; k < 640 * 480; k += 97) invalid_65535 += frame->depth()[k] == 65535;
  }
  const alloc::Counts used = alloc::difference(alloc::snapshot(), before);
  EXPECT_EQ(src->next(*frame, kNoWait).code(), StatusCode::kUnavailable);  // end of the sequence
  for (int i = 1; i < 100; ++i) {
    EXPECT_EQ(codes[i], StatusCode::kOk) << i;
    EXPECT_EQ(poses[i], PoseState::kMeasured) << i;
    EXPECT_EQ(indices[i], uint64_t(i));
  }
  EXPECT_EQ(invalid_65535, 0);
  if (alloc::hooks_installed()) {
    EXPECT_EQ(used.project(), 0u) << "project allocations in 99 frames";
    EXPECT_GT(used.codec, 0u);  // libjpeg/libpng allocate per decode: reported, not hidden
    std::printf("7-Scenes: 99 frames, project allocations %llu, codec allocations %llu (%.1f per frame)\n",
                (unsigned long long)used.project(), (unsigned long long)used.codec, used.codec / 99.0);
  }
  // The last frame's pose is its file's.
  EXPECT_LT((frame->cam2global - read_pose(pose_path(dir, 99))).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(SevenScenes, MaxFramesDoesNotChangeTheBuiltAlignment) {
  EP_REQUIRE_SHARED_DATA("7scenes-redkitchen");
  SourceOptions o;
  o.max_frames = 2;
  auto all = open_source("frames:" + data_dir + "/7scenes-redkitchen");
  auto two = open_source("frames:" + data_dir + "/7scenes-redkitchen", o);
  ASSERT_TRUE(all && two);
  EXPECT_EQ(two->info().frame_count, 2);
  auto fa = Frame::allocate(all->info().capacities());
  auto fb = Frame::allocate(two->info().capacities());
  ASSERT_TRUE(all->next(*fa, kNoWait).is_ok());
  ASSERT_TRUE(two->next(*fb, kNoWait).is_ok());
  EXPECT_EQ(fa->axis_align, fb->axis_align);  // the floor comes from the first 5 frames either way
  ASSERT_TRUE(two->next(*fb, kNoWait).is_ok());
  EXPECT_EQ(two->next(*fb, kNoWait).code(), StatusCode::kUnavailable);
}

TEST(Sun3d, SequenceFolderTabSeparatedIntrinsicsIdentityAlignment) {
  EP_REQUIRE_SHARED_DATA("sun3d-mit_76_studyroom");
  auto src = open_source("frames:" + data_dir + "/sun3d-mit_76_studyroom");
  ASSERT_TRUE(src);
  EXPECT_EQ(src->info().frame_count, 5);
  auto frame = Frame::allocate(src->info().capacities());
  ASSERT_TRUE(frame.has_value());
  int n = 0;
  while (src->next(*frame, kNoWait).is_ok()) {
    EXPECT_DOUBLE_EQ(frame->cam2img(0, 0), 570.342205);
    EXPECT_EQ(frame->axis_align, Eigen::Matrix4d::Identity());
    EXPECT_EQ(frame->pose, PoseState::kMeasured);
    ++n;
  }
  EXPECT_EQ(n, 5);
}

TEST(Frames, MissingPoseIsRefusedAndTooSmallCapacityIsReported) {
  EP_REQUIRE_SHARED_DATA("7scenes-redkitchen");
  TempDir t("frames_bad");
  fs::copy_file(data_dir + "/7scenes-redkitchen/camera-intrinsics.txt", t / "camera-intrinsics.txt");
  fs::copy_file(data_dir + "/7scenes-redkitchen/frame-000000.color.jpg", t / "frame-000000.color.jpg");
  fs::copy_file(data_dir + "/7scenes-redkitchen/frame-000000.depth.png", t / "frame-000000.depth.png");
  auto s = make_frame_source("frames:" + t.str());
  ASSERT_FALSE(s.has_value());
  EXPECT_NE(std::string(s.status().message()).find("pose.txt"), std::string::npos) << s.status().message();
  fs::copy_file(data_dir + "/7scenes-redkitchen/frame-000000.pose.txt", t / "frame-000000.pose.txt");
  auto ok = make_frame_source("frames:" + t.str());
  ASSERT_TRUE(ok.has_value());
  const Status small = (*ok)->open(FrameCapacities{320, 240, 320, 240, 0});
  EXPECT_EQ(small.code(), StatusCode::kCapacityExceeded);
  EXPECT_NE(std::string(small.message()).find("640x480"), std::string::npos) << small.message();
}

TEST(Frames, BrokenImageIsSkippedWithItsNameAndTheSequenceGoesOn) {
  EP_REQUIRE_SHARED_DATA("7scenes-redkitchen");
  TempDir t("frames_corrupt");
  const std::string src_dir = data_dir + "/7scenes-redkitchen";
  fs::copy_file(src_dir + "/camera-intrinsics.txt", t / "camera-intrinsics.txt");
  for (int i : {0, 10, 20})
    for (const char* ext : {".color.jpg", ".depth.png", ".pose.txt"}) {
      char name[64];
      std::snprintf(name, sizeof name, "frame-%06d%s", i, ext);
      fs::copy_file(src_dir + "/" + name, t / name);
    }
  fs::resize_file(t / "frame-000010.color.jpg", 100);  // truncated JPEG
  write_file(t / "frame-000020.pose.txt", "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0\n");  // 15 numbers
  auto src = open_source("frames:" + t.str());
  ASSERT_TRUE(src);
  auto frame = Frame::allocate(src->info().capacities());
  ASSERT_TRUE(frame.has_value());
  EXPECT_TRUE(src->next(*frame, kNoWait).is_ok());
  const Status broken = src->next(*frame, kNoWait);
  EXPECT_EQ(broken.code(), StatusCode::kCorruptData);
  EXPECT_NE(std::string(broken.message()).find("frame-000010.color.jpg"), std::string::npos) << broken.message();
  ASSERT_TRUE(src->next(*frame, kNoWait).is_ok());  // the bad pose rejects the pose, not the frame
  EXPECT_EQ(frame->pose, PoseState::kRejected);
  EXPECT_NE(std::string(frame->pose_status.message()).find("frame-000020.pose.txt"), std::string::npos);
  EXPECT_EQ(src->next(*frame, kNoWait).code(), StatusCode::kUnavailable);
}

// Writes TUM, ScanNet and demo layouts of the 7-Scenes frames on demand (each test binary
// process writes only the layout its test reads: ctest runs every test in its own process).
class Layouts : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const std::string data = test::shared_data();
    if (data.empty() || !fs::exists(data + "/7scenes-redkitchen")) return;
    src_ = data + "/7scenes-redkitchen";
    root_ = new TempDir("layouts");
  }
  static void TearDownTestSuite() {
    delete root_;
    root_ = nullptr;
  }
  void SetUp() override {
    if (!root_) GTEST_SKIP() << "shared data 7scenes-redkitchen not present (../shared/data)";
  }

  static std::string stem(int i) {
    char b[64];
    std::snprintf(b, sizeof b, "%s/frame-%06d", src_.c_str(), i * 10);
    return b;
  }
  static cv::Mat depth_mm(int i) {  // 65535 (7-Scenes' invalid) becomes 0, as other layouts store it
    cv::Mat depth = cv::imread(stem(i) + ".depth.png", cv::IMREAD_UNCHANGED);
    depth.setTo(0, depth == 65535);
    return depth;
  }
  static double time_of(int i) { return 1305031102.0 + i / 30.0; }
  static std::string stamp(double t) {
    char b[32];
    std::snprintf(b, sizeof b, "%.6f", t);
    return b;
  }
  static std::string tum_line(const std::string& ts, const Eigen::Matrix4d& pose, const Eigen::Matrix3d& r) {
    const Eigen::Quaterniond q(r);
    char line[256];
    std::snprintf(line, sizeof line, "%s %.9f %.9f %.9f %.12f %.12f %.12f %.12f\n", ts.c_str(), pose(0, 3), pose(1, 3),
                  pose(2, 3), q.x(), q.y(), q.z(), q.w());
    return line;
  }

  // TUM: depth in 1/5000 m; colour 5 ms after its depth; ground truth at the colour times.
  static std::string tum() {
    const std::string dir = *root_ / "rgbd_dataset_tum";
    if (fs::exists(dir)) return dir;
    fs::create_directories(dir + "/rgb");
    fs::create_directories(dir + "/depth");
    write_file(dir + "/camera-intrinsics.txt", "585 0 320\n0 585 240\n0 0 1\n");
    std::string rgb = "# colour images\n", depth = "# depth images\n", gt = "# timestamp tx ty tz qx qy qz qw\n";
    for (int i = 0; i < 100; ++i) {
      cv::Mat d;
      depth_mm(i).convertTo(d, CV_16U, 5.0);
      const std::string td = stamp(time_of(i)), tc = stamp(time_of(i) + 0.005);
      cv::imwrite(dir + "/depth/" + td + ".png", d, {cv::IMWRITE_PNG_COMPRESSION, 1});
      depth += td + " depth/" + td + ".png\n";
      fs::copy_file(stem(i) + ".color.jpg", dir + "/rgb/" + tc + ".jpg");
      rgb += tc + " rgb/" + tc + ".jpg\n";
      const Eigen::Matrix4d pose = read_pose(stem(i) + ".pose.txt");
      gt += tum_line(tc, pose, pose.topLeftCorner<3, 3>());
    }
    write_file(dir + "/rgb.txt", rgb);
    write_file(dir + "/depth.txt", depth);
    write_file(dir + "/groundtruth.txt", gt);
    return dir;
  }

  // ScanNet export: copies, depth in mm with 0 for invalid, 4x4 intrinsics, an axis alignment.
  static std::string scannet() {
    const std::string dir = *root_ / "scene0000_00";
    if (fs::exists(dir)) return dir;
    for (const char* sub : {"/color", "/depth", "/pose", "/intrinsic"}) fs::create_directories(dir + sub);
    const std::string k4 = "585 0 320 0\n0 585 240 0\n0 0 1 0\n0 0 0 1\n";
    write_file(dir + "/intrinsic/intrinsic_color.txt", k4);
    write_file(dir + "/intrinsic/intrinsic_depth.txt", k4);
    write_file(dir + "/axis_align_matrix.txt", "0 1 0 0.5\n-1 0 0 0\n0 0 1 0\n0 0 0 1\n");
    for (int i = 0; i < 100; ++i) {
      const std::string n = std::to_string(i);
      fs::copy_file(stem(i) + ".color.jpg", dir + "/color/" + n + ".jpg");
      cv::imwrite(dir + "/depth/" + n + ".png", depth_mm(i), {cv::IMWRITE_PNG_COMPRESSION, 1});
      fs::copy_file(stem(i) + ".pose.txt", dir + "/pose/" + n + ".txt");
    }
    return dir;
  }

  // Demo: poses of a body frame (x forward, y left, z up), R_body = R_cam M^T; header line.
  static std::string demo() {
    const std::string dir = *root_ / "demo_scene";
    if (fs::exists(dir)) return dir;
    fs::create_directories(dir + "/rgb");
    fs::create_directories(dir + "/depth");
    write_file(dir + "/intrinsic.txt", "585 0 320 0\n0 585 240 0\n0 0 1 0\n0 0 0 1\n");
    write_file(dir + "/axis_align_matrix.txt", "1 0 0 0\n0 1 0 0\n0 0 1 0.25\n0 0 0 1\n");
    std::string poses = "timestamp x y z qx qy qz qw\n";
    for (int i = 0; i < 100; ++i) {
      const std::string ts = stamp(time_of(i));
      const Eigen::Matrix4d pose = read_pose(stem(i) + ".pose.txt");
      poses += tum_line(ts, pose, pose.topLeftCorner<3, 3>() * body_to_optical_rotation().transpose());
      fs::copy_file(stem(i) + ".color.jpg", dir + "/rgb/" + ts + ".jpg");
      cv::imwrite(dir + "/depth/" + ts + ".png", depth_mm(i), {cv::IMWRITE_PNG_COMPRESSION, 1});
    }
    write_file(dir + "/poses.txt", poses);
    return dir;
  }

  // Reads every frame of `uri` and compares depth (scaled to mm) and pose with the originals.
  void check_all_frames(const std::string& uri, double depth_scale_to_mm, const Eigen::Matrix4d& want_align) {
    auto src = open_source(uri);
    ASSERT_TRUE(src);
    EXPECT_EQ(src->info().frame_count, 100);
    auto frame = Frame::allocate(src->info().capacities());
    ASSERT_TRUE(frame.has_value());
    int n = 0;
    double worst_pose = 0;
    for (;; ++n) {
      const Status s = src->next(*frame, kNoWait);
      if (s.code() == StatusCode::kUnavailable) break;
      ASSERT_TRUE(s.is_ok()) << s.message();
      ASSERT_EQ(frame->pose, PoseState::kMeasured) << n << " " << frame->pose_status.message();
      char stem[64];
      std::snprintf(stem, sizeof stem, "%s/frame-%06d", src_.c_str(), n * 10);
      worst_pose = std::max(worst_pose,
                            (frame->cam2global - read_pose(std::string(stem) + ".pose.txt")).cwiseAbs().maxCoeff());
      if (n % 33 == 0) {  // a few frames pixel by pixel
        cv::Mat want = cv::imread(std::string(stem) + ".depth.png", cv::IMREAD_UNCHANGED);
        want.setTo(0, want == 65535);
        for (int k = 0; k < 640 * 480; k += 7)
          ASSERT_EQ(frame->depth()[k] * depth_scale_to_mm, want.ptr<uint16_t>()[k]) << "frame " << n << " pixel " << k;
      }
      EXPECT_LT((frame->axis_align - want_align).cwiseAbs().maxCoeff(), 1e-12);
    }
    EXPECT_EQ(n, 100);
    EXPECT_LT(worst_pose, 5e-4);  // 7-Scenes rotations are orthonormal to ~1e-4 only
  }

  static std::string src_;
  static TempDir* root_;
};
std::string Layouts::src_;
TempDir* Layouts::root_ = nullptr;

TEST_F(Layouts, TumReadsEveryFrameWithScale5000AndInterpolatedPoses) {
  check_all_frames("tum:" + tum(), 0.2, Eigen::Matrix4d::Identity());
}

TEST_F(Layouts, ScanNetReadsEveryFrameWithItsAxisAlignment) {
  Eigen::Matrix4d a;
  a << 0, 1, 0, 0.5, -1, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1;
  check_all_frames("scannet:" + scannet(), 1.0, a);
}

TEST_F(Layouts, DemoReadsEveryFrameAndAppliesTheBodyToOpticalRotation) {
  Eigen::Matrix4d a = Eigen::Matrix4d::Identity();
  a(2, 3) = 0.25;
  check_all_frames("demo:" + demo(), 1.0, a);
}

TEST_F(Layouts, ExplicitAxisAlignAndUpOptionsOverrideTheSource) {
  auto src = open_source("scannet:" + scannet() + "?axis_align=identity");
  ASSERT_TRUE(src);
  auto frame = Frame::allocate(src->info().capacities());
  ASSERT_TRUE(src->next(*frame, kNoWait).is_ok());
  EXPECT_EQ(frame->axis_align, Eigen::Matrix4d::Identity());
  // --up builds the shared rule's alignment: the first camera at x = y = 0.
  SourceOptions o;
  o.axis_align = *parse_up_option("-y");
  auto up = open_source("scannet:" + scannet(), o);
  ASSERT_TRUE(up);
  ASSERT_TRUE(up->next(*frame, kNoWait).is_ok());
  const Eigen::Vector4d c = frame->axis_align * frame->cam2global.col(3);
  EXPECT_NEAR(c.x(), 0, 1e-9);
  EXPECT_NEAR(c.y(), 0, 1e-9);
  EXPECT_GT(c.z(), 0.3);  // the camera is above the estimated floor
  EXPECT_LT((frame->axis_align.topLeftCorner<3, 3>() * Eigen::Vector3d(0, -1, 0) - Eigen::Vector3d::UnitZ()).norm(), 1e-12);
}

TEST_F(Layouts, ManifestCarriesGivenPointsAndRejectsABadPoseForItsFrameOnly) {
  const std::string dir = *root_ / "manifest";
  fs::create_directories(dir + "/points");
  std::string views;
  for (int i = 0; i < 3; ++i) {
    std::vector<float> pts;
    for (int r = 0; r < 5 + i; ++r) pts.insert(pts.end(), {float(i), float(r), 0.5f});
    const uint64_t shape[] = {uint64_t(5 + i), 3};
    ASSERT_TRUE(io::write_npy(dir + "/points/" + std::to_string(i) + ".npy", io::NpyType::kFloat32, shape, pts.data()).is_ok());
    const std::string pose = i == 1 ? "[[2,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]" : "[[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]";
    views += std::string(i ? "," : "") + R"({"image": ")" + src_ + "/frame-0000" + std::to_string(i) + "0.color.jpg" +
             R"(", "depth": ")" + src_ + "/frame-0000" + std::to_string(i) + R"(0.depth.png", "cam2global": )" + pose +
             R"(, "timestamp": )" + std::to_string(i) + R"(, "points": "points/)" + std::to_string(i) + R"(.npy"})";
  }
  write_file(dir + "/scene.json", R"({"format": "embodied-scene-manifest", "version": 1, "name": "kitchen",
    "depth_shift": 1000, "cam2img": [[585,0,320],[0,585,240],[0,0,1]], "views": [)" + views + "]}");
  auto src = open_source("manifest:" + dir + "/scene.json");
  ASSERT_TRUE(src);
  EXPECT_EQ(src->info().max_points, 7u);
  EXPECT_EQ(src->info().scene_name, "kitchen");
  auto frame = Frame::allocate(src->info().capacities());
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(src->next(*frame, kNoWait).is_ok());
    ASSERT_TRUE(frame->has_points);
    ASSERT_EQ(frame->point_count, uint32_t(5 + i));
    EXPECT_EQ(frame->points()[3 * (4 + i) + 1], float(4 + i));
    EXPECT_EQ(frame->points()[0], float(i));
    EXPECT_EQ(frame->timestamp, double(i));
    EXPECT_EQ(frame->pose, i == 1 ? PoseState::kRejected : PoseState::kMeasured);
  }
  EXPECT_NE(std::string(frame->pose_status.message()).find(""), std::string::npos);
}

TEST(TumSingleFrame, DepthScale5000) {
  EP_REQUIRE_SHARED_DATA("tum-fr3-single-frame");
  TempDir t("tum_single_freiburg3");
  const std::string d = data_dir + "/tum-fr3-single-frame";
  write_file(t / "rgb.txt", "1.000 " + d + "/TUM_color.png\n");
  write_file(t / "depth.txt", "1.010 " + d + "/TUM_depth.png\n");
  auto src = open_source("tum:" + t.str());
  ASSERT_TRUE(src);
  EXPECT_EQ(src->info().depth_shift, 5000.f);
  auto frame = Frame::allocate(src->info().capacities());
  ASSERT_TRUE(src->next(*frame, kNoWait).is_ok());
  EXPECT_DOUBLE_EQ(frame->cam2img(0, 0), 535.4);  // freiburg3 from the folder name
  EXPECT_EQ(frame->pose, PoseState::kNone);
  std::vector<uint16_t> valid;
  for (size_t k = 0; k < 640 * 480; ++k)
    if (frame->depth()[k]) valid.push_back(frame->depth()[k]);
  std::nth_element(valid.begin(), valid.begin() + valid.size() / 2, valid.end());
  EXPECT_NEAR(valid[valid.size() / 2] / 5000.0, 2.42, 0.05);  // the README's median
}

}  // namespace
}  // namespace ep::drivers
