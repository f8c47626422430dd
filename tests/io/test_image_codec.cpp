// io/image_codec against OpenCV's imgcodecs (the decoder the official code reads images with):
// the same pixels for the real recordings and for every PNG / JPEG kind OpenCV writes, and a
// clear refusal of what is truncated, corrupt, of the wrong size or of the wrong kind.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "drivers/drivers_test_support.h"
#include "embodied/io/image_codec.h"

namespace ep::io {
namespace {

namespace fs = std::filesystem;
using drivers::test::TempDir;

std::vector<uint8_t> read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

std::vector<uint8_t> encode(const cv::Mat& m, const char* ext, std::vector<int> params = {}) {
  std::vector<uint8_t> out;
  EXPECT_TRUE(cv::imencode(ext, m, out, params));
  return out;
}

cv::Mat random_image(int rows, int cols, int type, uint32_t seed) {
  cv::Mat m(rows, cols, type);
  cv::RNG rng(seed);
  rng.fill(m, cv::RNG::UNIFORM, 0, (CV_MAT_DEPTH(type) == CV_16U) ? 65536 : 256);
  return m;
}

// Our BGR decode equals cv::imdecode(IMREAD_COLOR), byte for byte.
void expect_same_bgr(const std::vector<uint8_t>& bytes, const std::string& what) {
  const cv::Mat want = cv::imdecode(bytes, cv::IMREAD_COLOR);
  ASSERT_FALSE(want.empty()) << what;
  std::vector<uint8_t> got(size_t(want.total()) * 3 + 8, 0xA5);
  const Status s = decode_bgr8(bytes, got.data(), uint32_t(want.cols), uint32_t(want.rows), what.c_str());
  ASSERT_TRUE(s.is_ok()) << s.message();
  EXPECT_EQ(std::memcmp(got.data(), want.data, want.total() * 3), 0) << what;
  for (size_t i = want.total() * 3; i < got.size(); ++i) ASSERT_EQ(got[i], 0xA5) << what << ": wrote past the image";
}

void expect_same_grey16(const std::vector<uint8_t>& bytes, const std::string& what) {
  const cv::Mat want = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
  ASSERT_EQ(want.type(), CV_16UC1) << what;
  std::vector<uint16_t> got(want.total());
  const Status s = decode_grey16(bytes, got.data(), uint32_t(want.cols), uint32_t(want.rows), what.c_str());
  ASSERT_TRUE(s.is_ok()) << s.message();
  EXPECT_EQ(std::memcmp(got.data(), want.data, want.total() * 2), 0) << what;
}

TEST(ImageCodec, RealRecordingsDecodeAsOpenCvDoes) {
  EP_REQUIRE_SHARED_DATA("7scenes-redkitchen");
  int jpegs = 0, pngs = 0;
  for (const auto& e : fs::directory_iterator(data_dir + "/7scenes-redkitchen")) {
    const std::string p = e.path().string();
    if (p.ends_with(".color.jpg") && jpegs < 20) {
      expect_same_bgr(read_bytes(p), p);
      ++jpegs;
    } else if (p.ends_with(".depth.png") && pngs < 20) {
      expect_same_grey16(read_bytes(p), p);
      ++pngs;
    }
  }
  EXPECT_EQ(jpegs, 20);
  EXPECT_EQ(pngs, 20);
  for (const char* f : {"tum-fr3-single-frame/TUM_color.png", "sunrgbd-000017/000017.jpg"}) {
    const std::string p = data_dir + "/" + f;
    if (fs::exists(p)) expect_same_bgr(read_bytes(p), p);
  }
  const std::string tum_depth = data_dir + "/tum-fr3-single-frame/TUM_depth.png";
  if (fs::exists(tum_depth)) expect_same_grey16(read_bytes(tum_depth), tum_depth);
}

TEST(ImageCodec, EveryKindOpenCvWritesDecodesTheSame) {
  const cv::Mat bgr = random_image(37, 53, CV_8UC3, 1), grey = random_image(37, 53, CV_8UC1, 2);
  const cv::Mat bgra = random_image(37, 53, CV_8UC4, 3), bgr16 = random_image(37, 53, CV_16UC3, 4);
  expect_same_bgr(encode(bgr, ".png"), "png bgr");
  expect_same_bgr(encode(grey, ".png"), "png grey");
  expect_same_bgr(encode(bgra, ".png"), "png bgra");
  expect_same_bgr(encode(bgr16, ".png"), "png 16-bit colour");
  expect_same_bgr(encode(bgr, ".jpg", {cv::IMWRITE_JPEG_QUALITY, 90}), "jpeg 4:2:0");
  expect_same_bgr(encode(grey, ".jpg"), "jpeg grey");
  expect_same_bgr(encode(bgr, ".jpg", {cv::IMWRITE_JPEG_PROGRESSIVE, 1}), "jpeg progressive");
  expect_same_bgr(encode(bgr, ".jpg", {cv::IMWRITE_JPEG_OPTIMIZE, 1, cv::IMWRITE_JPEG_RST_INTERVAL, 4}),
                  "jpeg optimised huffman tables, restart markers");
  expect_same_grey16(encode(random_image(29, 31, CV_16UC1, 5), ".png"), "png 16-bit grey");
}

TEST(ImageCodec, InfoReadsTheHeaderOnly) {
  const std::vector<uint8_t> png = encode(random_image(7, 9, CV_16UC1, 6), ".png");
  auto info = read_image_info(png, "png");
  ASSERT_TRUE(info.has_value()) << info.status().message();
  EXPECT_EQ(info->format, ImageFormat::kPng);
  EXPECT_EQ(info->width, 9u);
  EXPECT_EQ(info->height, 7u);
  EXPECT_EQ(info->channels, 1);
  EXPECT_EQ(info->depth_bits, 16);
  const std::vector<uint8_t> jpg = encode(random_image(11, 13, CV_8UC3, 7), ".jpg");
  info = read_image_info(jpg, "jpeg");
  ASSERT_TRUE(info.has_value()) << info.status().message();
  EXPECT_EQ(info->format, ImageFormat::kJpeg);
  EXPECT_EQ(info->width, 13u);
  EXPECT_EQ(info->height, 11u);
  EXPECT_EQ(info->channels, 3);
  const uint8_t text[] = "not an image at all";
  EXPECT_EQ(read_image_info(text, "text").status().code(), StatusCode::kCorruptData);
}

// The refusals: each kCorruptData with its reason, nothing half decoded handed back as a frame.
TEST(ImageCodec, TruncatedCorruptAndMismatchedImagesAreRefused) {
  const cv::Mat bgr = random_image(64, 80, CV_8UC3, 8);
  std::vector<uint8_t> jpg = encode(bgr, ".jpg");
  std::vector<uint8_t> out(64 * 80 * 3);
  auto refused = [&](std::span<const uint8_t> bytes, uint32_t w, uint32_t h, const char* reason) {
    const Status s = decode_bgr8(bytes, out.data(), w, h, "frame 7");
    EXPECT_EQ(s.code(), StatusCode::kCorruptData) << reason;
    EXPECT_NE(std::string(s.message()).find("frame 7"), std::string::npos) << s.message();
    return std::string(s.message());
  };
  refused(std::span<const uint8_t>(jpg).first(jpg.size() / 2), 80, 64, "a JPEG cut in half");
  refused(std::span<const uint8_t>(jpg).first(400), 80, 64, "a JPEG cut in its header");
  refused(jpg, 81, 64, "the wrong width");
  std::vector<uint8_t> flipped = jpg;
  for (size_t i = flipped.size() / 2; i < flipped.size() / 2 + 64; ++i) flipped[i] ^= 0x5A;
  // A flipped run inside the entropy-coded data may still decode to (wrong) pixels without a
  // libjpeg warning; cutting the end marker never does.
  refused(std::span<const uint8_t>(flipped).first(flipped.size() - 2), 80, 64, "no end marker");
  refused({}, 80, 64, "empty");
  const std::vector<uint8_t> png = encode(bgr, ".png");
  EXPECT_NE(refused(std::span<const uint8_t>(png).first(png.size() - 20), 80, 64, "a PNG without its trailer")
                .find("PNG"),
            std::string::npos);
  refused(std::span<const uint8_t>(png).first(png.size() / 2), 80, 64, "a PNG cut in half");
  std::vector<uint8_t> bad_crc = png;
  bad_crc[40] ^= 0xFF;  // inside IHDR or the first IDAT: a critical chunk's CRC fails
  refused(bad_crc, 80, 64, "a PNG with a broken chunk");
  // 16-bit depth: an 8-bit PNG or a JPEG is not a depth image.
  std::vector<uint16_t> depth(64 * 80);
  EXPECT_EQ(decode_grey16(encode(random_image(64, 80, CV_8UC1, 9), ".png"), depth.data(), 80, 64, "d").code(),
            StatusCode::kCorruptData);
  EXPECT_EQ(decode_grey16(jpg, depth.data(), 80, 64, "d").code(), StatusCode::kCorruptData);
}

TEST(ImageCodec, WrittenPngsReadBackExactlyAndOpenCvAgrees) {
  TempDir t("png_write");
  const cv::Mat bgr = random_image(21, 34, CV_8UC3, 10);
  const cv::Mat d = random_image(21, 34, CV_16UC1, 11);
  ASSERT_TRUE(write_png_bgr8(t.str() + "/c.png", bgr.data, 34, 21, bgr.step, 1).is_ok());
  ASSERT_TRUE(write_png_grey16(t.str() + "/d.png", reinterpret_cast<const uint16_t*>(d.data), 34, 21).is_ok());
  const cv::Mat c2 = cv::imread(t.str() + "/c.png", cv::IMREAD_UNCHANGED);
  const cv::Mat d2 = cv::imread(t.str() + "/d.png", cv::IMREAD_UNCHANGED);
  ASSERT_EQ(c2.type(), CV_8UC3);
  ASSERT_EQ(d2.type(), CV_16UC1);
  EXPECT_EQ(cv::norm(c2, bgr, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(d2, d, cv::NORM_INF), 0);
  std::vector<uint8_t> back(21 * 34 * 3);
  ASSERT_TRUE(decode_bgr8(read_bytes(t.str() + "/c.png"), back.data(), 34, 21, "c").is_ok());
  EXPECT_EQ(std::memcmp(back.data(), bgr.data, back.size()), 0);
  EXPECT_EQ(write_png_bgr8(t.str() + "/no/such/dir/x.png", bgr.data, 34, 21, bgr.step).code(), StatusCode::kIoError);
}

}  // namespace
}  // namespace ep::io
