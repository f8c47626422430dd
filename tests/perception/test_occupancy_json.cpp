// The occupancy answer line: base64 against RFC 4648's vectors, the line's members parsed back
// (labels decoded in [x][y][z] order, z fastest), the start-up size bound, overflow refused,
// no heap in the writer.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "embodied/core/alloc_stats.h"
#include "embodied/io/base64.h"
#include "embodied/perception/occupancy_json.h"

namespace ep::perception {
namespace {

std::string b64(const std::string& s) {
  std::vector<char> out(io::base64_size(s.size()) + 1);
  const size_t n = io::base64_encode({reinterpret_cast<const uint8_t*>(s.data()), s.size()}, out);
  return std::string(out.data(), n);
}

std::vector<uint8_t> unb64(const std::string& s) {
  auto val = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    return c == '+' ? 62 : c == '/' ? 63 : -1;
  };
  std::vector<uint8_t> out;
  uint32_t acc = 0;
  int bits = 0;
  for (char c : s) {
    const int v = val(c);
    if (v < 0) break;
    acc = acc << 6 | uint32_t(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(uint8_t(acc >> bits));
    }
  }
  return out;
}

TEST(Base64, Rfc4648Vectors) {
  EXPECT_EQ(b64(""), "");
  EXPECT_EQ(b64("f"), "Zg==");
  EXPECT_EQ(b64("fo"), "Zm8=");
  EXPECT_EQ(b64("foo"), "Zm9v");
  EXPECT_EQ(b64("foob"), "Zm9vYg==");
  EXPECT_EQ(b64("fooba"), "Zm9vYmE=");
  EXPECT_EQ(b64("foobar"), "Zm9vYmFy");
  const uint8_t hi[] = {0xfb, 0xff, 0xbf};
  char out[4];
  ASSERT_EQ(io::base64_encode(hi, out), 4u);
  EXPECT_EQ(std::string(out, 4), "+/+/");
  char small[3];
  EXPECT_EQ(io::base64_encode(hi, small), 0u) << "a buffer too small is refused";
}

TEST(OccupancyJson, LineParsesBackWithLabelsInGridOrder) {
  const std::array<uint32_t, 3> shape = {5, 4, 3};
  std::vector<uint8_t> labels(5 * 4 * 3);
  for (uint32_t x = 0; x < 5; ++x)
    for (uint32_t y = 0; y < 4; ++y)
      for (uint32_t z = 0; z < 3; ++z) labels[(x * 4 + y) * 3 + z] = uint8_t((x * 16 + y * 4 + z) % 81);
  std::vector<std::string_view> names = {"empty", "floor", "wall \"x\""};
  for (int i = 3; i < 81; ++i) names.push_back("class");
  const StageLatency latency[] = {{"image", 1.5}, {"neck", 20.25}};
  const NamedCounter extra[] = {{"occupied_cells", 59}};
  OccupancyAnswerJson a;
  a.frame = 7;
  a.timestamp = 12.5;
  a.shape = shape;
  a.labels = labels;
  a.class_names = names;
  a.latency_ms = latency;
  a.host_bytes = 11;
  a.device_bytes = 22;
  a.refused_frames = 3;
  a.extra_counters = extra;
  std::vector<char> buf(occupancy_json_bytes(labels.size(), names));
  const alloc::Counts before = alloc::snapshot();
  auto n = write_occupancy_json_line(a, buf);
  const alloc::Counts used = alloc::difference(alloc::snapshot(), before);
  ASSERT_TRUE(n.has_value()) << n.status().message();
  if (alloc::hooks_installed()) {
    EXPECT_EQ(used.project(), 0u);
  }
  ASSERT_EQ(buf[*n - 1], '\n');
  const auto j = nlohmann::json::parse(std::string(buf.data(), *n));
  EXPECT_EQ(j["frame"], 7);
  EXPECT_DOUBLE_EQ(j["timestamp"].get<double>(), 12.5);
  const auto& o = j["occupancy"];
  EXPECT_EQ(o["shape"], nlohmann::json({5, 4, 3}));
  EXPECT_NEAR(o["origin"][2].get<double>(), -0.78, 1e-6);
  EXPECT_NEAR(o["cell_size"].get<double>(), 0.16, 1e-6);
  EXPECT_EQ(o["class_names"].size(), 81u);
  EXPECT_EQ(o["class_names"][2], "wall \"x\"");
  EXPECT_EQ(unb64(o["labels_b64"].get<std::string>()), labels);
  EXPECT_DOUBLE_EQ(j["latency_ms"]["neck"].get<double>(), 20.25);
  EXPECT_EQ(j["memory"]["device_bytes"], 22);
  EXPECT_EQ(j["counters"]["refused_frames"], 3);
  EXPECT_EQ(j["counters"]["occupied_cells"], 59);

  a.timestamp.reset();
  ASSERT_TRUE(write_occupancy_json_line(a, buf).has_value());
  EXPECT_TRUE(nlohmann::json::parse(std::string(buf.data()))["timestamp"].is_null());

  std::vector<char> small(*n / 2);
  auto refused = write_occupancy_json_line(a, small);
  ASSERT_FALSE(refused.has_value());
  EXPECT_EQ(refused.status().code(), StatusCode::kCapacityExceeded);
}

}  // namespace
}  // namespace ep::perception
