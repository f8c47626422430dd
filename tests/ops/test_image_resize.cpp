#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "embodied/core/alloc_stats.h"
#include "embodied/io/npy.h"
#include "embodied/ops/image_resize.h"

namespace ep::ops {
namespace {

namespace fs = std::filesystem;

std::string source_dir() {
  const char* s = std::getenv("EP_SOURCE_DIR");
  return s ? s : "";
}

// Python with cv2: EP_PYTHON, else the system interpreter (where Debian's python3-opencv lives).
std::string python() {
  const char* p = std::getenv("EP_PYTHON");
  return p ? p : "/usr/bin/python3";
}

std::vector<uint8_t> random_image(uint32_t w, uint32_t h, uint32_t seed) {
  std::mt19937 rng(seed);
  std::vector<uint8_t> v(size_t(w) * h * 3);
  for (auto& b : v) b = static_cast<uint8_t>(rng() & 0xff);
  return v;
}

struct Size {
  uint32_t w, h;
};

// Runs the cv2 script on `source` and checks resize_bgr8 against each of its outputs, byte for byte.
void expect_bit_exact_with_cv2(const std::string& source, std::initializer_list<Size> sizes) {
  const std::string script = source_dir() + "/tests/ops/cv2_resize_expected.py";
  if (source_dir().empty() || !fs::exists(script)) GTEST_SKIP() << "EP_SOURCE_DIR not set";
  const fs::path dir = fs::path(::testing::TempDir()) / ("ep_resize_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::string cmd = "'" + python() + "' '" + script + "' '" + source + "' '" + dir.string() + "'";
  for (Size s : sizes) cmd += " " + std::to_string(s.w) + "x" + std::to_string(s.h);
  const int rc = std::system(cmd.c_str());
  if (WIFEXITED(rc) && WEXITSTATUS(rc) == 77) GTEST_SKIP() << python() << " has no cv2";
  ASSERT_TRUE(WIFEXITED(rc) && WEXITSTATUS(rc) == 0) << "failed: " << cmd;

  auto src = io::read_npy((dir / "src.npy").string());
  ASSERT_TRUE(src.has_value()) << src.status().message();
  ASSERT_EQ(src->header.type, io::NpyType::kUint8);
  ASSERT_EQ(src->header.shape.size(), 3u);
  const uint32_t sh = uint32_t(src->header.shape[0]), sw = uint32_t(src->header.shape[1]);
  const ConstImageBgr8 in{src->data.data(), sw, sh, size_t(sw) * 3};
  for (Size s : sizes) {
    auto want = io::read_npy((dir / ("resized_" + std::to_string(s.w) + "x" + std::to_string(s.h) + ".npy")).string());
    ASSERT_TRUE(want.has_value()) << want.status().message();
    ASSERT_EQ(want->data.size(), size_t(s.w) * s.h * 3);
    std::vector<uint8_t> got(want->data.size());
    ASSERT_TRUE(resize_bgr8(in, {got.data(), s.w, s.h, size_t(s.w) * 3}).is_ok());
    size_t differing = 0;
    for (size_t i = 0; i < got.size(); ++i) differing += got[i] != want->data[i];
    EXPECT_EQ(differing, 0u) << sw << "x" << sh << " -> " << s.w << "x" << s.h;
  }
  fs::remove_all(dir);
}

TEST(ImageResize, BitExactWithPythonCv2OnARealImage) {
  const std::string image = source_dir() + "/../shared/data/7scenes-redkitchen/frame-000000.color.jpg";
  if (source_dir().empty() || !fs::exists(image)) GTEST_SKIP() << "no test image at " << image;
  // 640x480 -> the network's 480x480, an odd downscale and an odd upscale.
  expect_bit_exact_with_cv2(image, {{480, 480}, {333, 217}, {1001, 777}});
}

TEST(ImageResize, BitExactWithPythonCv2OnAnOddRandomImage) {
  const fs::path npy = fs::path(::testing::TempDir()) / ("ep_resize_src_" + std::to_string(::getpid()) + ".npy");
  auto img = random_image(37, 23, 5);
  const uint64_t shape[3] = {23, 37, 3};
  ASSERT_TRUE(io::write_npy(npy.string(), io::NpyType::kUint8, shape, img.data()).is_ok());
  expect_bit_exact_with_cv2(npy.string(), {{480, 480}, {17, 9}, {37, 23}});
  fs::remove(npy);
}

TEST(ImageResize, HonoursRowStrides) {
  const uint32_t w = 41, h = 29, dw = 19, dh = 31;
  auto tight = random_image(w, h, 9);
  const size_t stride = w * 3 + 13;
  std::vector<uint8_t> padded(stride * h, 0x55);
  for (uint32_t y = 0; y < h; ++y) std::copy_n(tight.begin() + y * w * 3, w * 3, padded.begin() + y * stride);
  std::vector<uint8_t> a(dw * dh * 3), b((dw * 3 + 7) * dh, 0xaa);
  ASSERT_TRUE(resize_bgr8({tight.data(), w, h, w * 3}, {a.data(), dw, dh, dw * 3}).is_ok());
  ASSERT_TRUE(resize_bgr8({padded.data(), w, h, stride}, {b.data(), dw, dh, dw * 3 + 7}).is_ok());
  for (uint32_t y = 0; y < dh; ++y) {
    for (uint32_t x = 0; x < dw * 3; ++x) ASSERT_EQ(a[y * dw * 3 + x], b[y * (dw * 3 + 7) + x]);
    for (uint32_t x = dw * 3; x < dw * 3 + 7; ++x) ASSERT_EQ(b[y * (dw * 3 + 7) + x], 0xaa) << "row padding written";
  }
}

TEST(ImageResize, AllocatesNothingOfTheProjectsAfterWarmUp) {
  if (!alloc::hooks_installed()) GTEST_SKIP() << "allocation hooks not linked";
  alloc::register_project_thread();
  auto src = random_image(640, 480, 3);
  std::vector<uint8_t> dst(480 * 480 * 3);
  const ConstImageBgr8 in{src.data(), 640, 480, 640 * 3};
  const ImageBgr8 out{dst.data(), 480, 480, 480 * 3};
  ASSERT_TRUE(resize_bgr8(in, out).is_ok());  // warm-up: OpenCV starts its thread pool
  const alloc::Counts before = alloc::snapshot();
  int failures = 0;
  for (int frame = 0; frame < 20; ++frame) failures += !resize_bgr8(in, out).is_ok();
  const alloc::Counts d = alloc::difference(alloc::snapshot(), before);
  EXPECT_EQ(failures, 0);
  EXPECT_EQ(d.project(), 0u) << "project allocations in 20 resizes (codec: " << d.codec << ", driver: " << d.driver << ")";
}

TEST(ImageResize, RejectsBadImages) {
  uint8_t buf[64] = {};
  EXPECT_EQ(resize_bgr8({nullptr, 2, 2, 6}, {buf, 2, 2, 6}).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(resize_bgr8({buf, 2, 2, 5}, {buf + 32, 2, 2, 6}).code(), StatusCode::kInvalidArgument);  // stride
  EXPECT_EQ(resize_bgr8({buf, 2, 2, 6}, {buf + 6, 2, 2, 6}).code(), StatusCode::kInvalidArgument);   // overlap
  EXPECT_EQ(resize_bgr8({buf, 2, 2, 6}, {buf + 32, 0, 2, 6}).code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(resize_bgr8({buf, 2, 2, 6}, {buf + 32, 3, 3, 9}).is_ok());
}

}  // namespace
}  // namespace ep::ops
