// Reads back one line written by perception/detection_json.h, for tests (allocates freely).
// Numbers come back as double; null becomes NaN (or an empty timestamp).
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "embodied/core/status.h"

namespace ep::test {

struct ReadBox {
  std::array<double, 3> center{}, size{}, euler_zxy{};
  std::string label;
  int64_t label_id = 0;
  double score = 0;
};

struct ReadAnswer {
  int64_t frame = 0;
  std::optional<double> timestamp;
  std::vector<ReadBox> boxes;
  std::vector<std::pair<std::string, double>> latency_ms;  // in line order
  uint64_t host_bytes = 0, device_bytes = 0;
  std::map<std::string, uint64_t> counters;
  std::vector<std::string> keys;                     // top-level keys, in line order
  std::map<std::string, std::string> extra_members;  // other top-level keys, re-serialised
};

// kCorruptData (with what was wrong) when the line is not one such JSON object.
Expected<ReadAnswer> read_detection_json_line(std::string_view line);

}  // namespace ep::test
