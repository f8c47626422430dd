#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "embodied/core/alloc_stats.h"
#include "detection_json_reader.h"
#include "embodied/perception/detection_json.h"

namespace ep::perception {
namespace {

// Three boxes with awkward values: float32 numbers that need all their digits, a NaN and an
// infinity (written null), a class name that needs escaping and a label with no name.
struct Sample {
  std::vector<float> boxes = {1.0f / 3, -2.5e-7f, 1e30f, 0.1f, 0.2f, 0.3f, 3.14159274f, 0, 0,
                              std::nanf(""), 4, 5, 6, 7, 8, -0.5f, 0.25f, -0.125f,
                              -1.17549435e-38f, 16777217.0f, 2, 1, 1, 1, 0, 0, 0};
  std::vector<uint32_t> labels = {0, 1, 300};
  std::vector<float> scores = {0.123456789f, INFINITY, 0.0100000007f};
  std::vector<std::string_view> names = {"chair", "shelf \"tall\"\\\n\x01"};
  std::vector<StageLatency> latency = {{"image", 12.5}, {"nms", 0.031}};
  std::vector<NamedCounter> extra = {{"points", 4321}};
  std::vector<JsonMember> members = {{"occupancy", "{\"voxels\":[1,2,3]}"}, {"grounding", "null"}};

  DetectionAnswer answer() const {
    DetectionAnswer a;
    a.frame = 41;
    a.timestamp = 1712345678.123456789;
    a.boxes = boxes;
    a.labels = labels;
    a.scores = scores;
    a.class_names = names;
    a.latency_ms = latency;
    a.host_bytes = 123456789012ull;
    a.device_bytes = 987654321ull;
    a.dropped_frames = 1;
    a.refused_frames = 2;
    a.voxel_overflow = 3;
    a.dropped_boxes = 4;
    a.extra_counters = extra;
    a.extra_members = members;
    return a;
  }
};

// float32 values come back exactly after parsing to double and casting to float.
void expect_float_round_trip(double got, float want) {
  if (!std::isfinite(want)) {
    EXPECT_TRUE(std::isnan(got));
  } else {
    EXPECT_EQ(float(got), want);
  }
}

TEST(DetectionJson, RoundTripsEveryField) {
  const Sample s;
  std::vector<char> buffer(4096);
  auto n = write_detection_json_line(s.answer(), buffer);
  ASSERT_TRUE(n.has_value()) << n.status().message();
  const std::string_view line(buffer.data(), *n);
  EXPECT_EQ(buffer[*n], '\0');
  auto r = test::read_detection_json_line(line);
  ASSERT_TRUE(r.has_value()) << r.status().message() << "\n" << line;
  EXPECT_EQ(r->keys, (std::vector<std::string>{"frame", "timestamp", "boxes", "latency_ms", "memory", "counters",
                                               "occupancy", "grounding"}));
  EXPECT_EQ(r->frame, 41);
  ASSERT_TRUE(r->timestamp.has_value());
  EXPECT_EQ(*r->timestamp, 1712345678.123456789);
  ASSERT_EQ(r->boxes.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    const float* b = &s.boxes[i * 9];
    for (int k = 0; k < 3; ++k) {
      expect_float_round_trip(r->boxes[i].center[k], b[k]);
      expect_float_round_trip(r->boxes[i].size[k], b[3 + k]);
      expect_float_round_trip(r->boxes[i].euler_zxy[k], b[6 + k]);
    }
    expect_float_round_trip(r->boxes[i].score, s.scores[i]);
    EXPECT_EQ(r->boxes[i].label_id, s.labels[i]);
  }
  EXPECT_EQ(r->boxes[0].label, "chair");
  EXPECT_EQ(r->boxes[1].label, std::string(s.names[1]));
  EXPECT_EQ(r->boxes[2].label, "class_300");
  EXPECT_EQ(r->latency_ms, (std::vector<std::pair<std::string, double>>{{"image", 12.5}, {"nms", 0.031}}));
  EXPECT_EQ(r->host_bytes, 123456789012ull);
  EXPECT_EQ(r->device_bytes, 987654321ull);
  EXPECT_EQ(r->counters, (std::map<std::string, uint64_t>{
                             {"dropped_frames", 1}, {"refused_frames", 2}, {"voxel_overflow", 3},
                             {"dropped_boxes", 4}, {"points", 4321}}));
  EXPECT_EQ(r->extra_members.at("occupancy"), "{\"voxels\":[1,2,3]}");
  EXPECT_EQ(r->extra_members.at("grounding"), "null");
  // Short floats stay short: 0.1f is written 0.1, not 0.100000001.
  EXPECT_NE(line.find("\"size\":[0.1,0.2,0.3]"), std::string_view::npos) << line;
}

TEST(DetectionJson, NoTimestampAndNoBoxes) {
  DetectionAnswer a;
  a.frame = 0;
  std::vector<char> buffer(512);
  auto n = write_detection_json_line(a, buffer);
  ASSERT_TRUE(n.has_value());
  EXPECT_EQ(std::string_view(buffer.data(), *n),
            "{\"frame\":0,\"timestamp\":null,\"boxes\":[],\"latency_ms\":{},"
            "\"memory\":{\"host_bytes\":0,\"device_bytes\":0},\"counters\":{\"dropped_frames\":0,"
            "\"refused_frames\":0,\"voxel_overflow\":0,\"dropped_boxes\":0}}\n");
  a.timestamp = std::nan("");
  ASSERT_TRUE(write_detection_json_line(a, buffer).has_value());
  EXPECT_FALSE(test::read_detection_json_line(buffer.data())->timestamp.has_value());
}

TEST(DetectionJson, ALineThatDoesNotFitIsRefused) {
  const Sample s;
  std::vector<char> buffer(4096);
  const size_t n = *write_detection_json_line(s.answer(), buffer);
  std::vector<char> exact(n + 1);
  EXPECT_TRUE(write_detection_json_line(s.answer(), exact).has_value());
  std::vector<char> short_by_one(n);
  EXPECT_EQ(write_detection_json_line(s.answer(), short_by_one).status().code(), StatusCode::kCapacityExceeded);
  EXPECT_EQ(write_detection_json_line(s.answer(), {}).status().code(), StatusCode::kCapacityExceeded);
  DetectionAnswer bad = s.answer();
  bad.scores = std::span(s.scores).first(2);
  EXPECT_EQ(write_detection_json_line(bad, buffer).status().code(), StatusCode::kInvalidArgument);
}

TEST(DetectionJson, TheBytesPerBoxBoundHolds) {
  // The longest numbers float32 has, a name of 8 bytes that all need \u escapes.
  const uint32_t k = 100;
  std::vector<float> boxes(k * 9, -1.17549421e-38f), scores(k, -3.40282347e38f);
  std::vector<uint32_t> labels(k, 0);
  const std::vector<std::string_view> names = {"\x01\x02\x03\x04\x05\x06\x07\x08"};
  DetectionAnswer a;
  a.boxes = boxes;
  a.labels = labels;
  a.scores = scores;
  a.class_names = names;
  std::vector<char> buffer(1 << 20);
  const size_t n = *write_detection_json_line(a, buffer);
  DetectionAnswer empty;
  const size_t base = *write_detection_json_line(empty, buffer);
  EXPECT_LE(n - base, k * detection_json_bytes_per_box(8));
  EXPECT_GT(n - base, k * detection_json_bytes_per_box(8) / 2);  // and is not wildly loose
}

TEST(DetectionJson, WritingAllocatesNothing) {
  if (!alloc::hooks_installed()) GTEST_SKIP() << "allocation hooks not linked";
  alloc::register_project_thread();
  const Sample s;
  const DetectionAnswer a = s.answer();
  std::vector<char> buffer(4096);
  const alloc::Counts before = alloc::snapshot();
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(write_detection_json_line(a, buffer).has_value());
  EXPECT_EQ(alloc::difference(alloc::snapshot(), before).project(), 0u);
}

TEST(DetectionJson, TheReaderRefusesWhatIsNotOneAnswerLine) {
  EXPECT_EQ(test::read_detection_json_line("{\"frame\":1}\n").status().code(), StatusCode::kCorruptData);
  EXPECT_EQ(test::read_detection_json_line("{\"frame\":").status().code(), StatusCode::kCorruptData);
  EXPECT_EQ(test::read_detection_json_line("[]\n").status().code(), StatusCode::kCorruptData);
}

}  // namespace
}  // namespace ep::perception
