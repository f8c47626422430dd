#include "detection_json_reader.h"

#include <cmath>
#include <exception>
#include <stdexcept>
#include <limits>

#include <nlohmann/json.hpp>

namespace ep::test {
namespace {

using nlohmann::ordered_json;

double number_or_nan(const ordered_json& v) {
  if (v.is_null()) return std::numeric_limits<double>::quiet_NaN();
  return v.get<double>();
}

std::array<double, 3> triple(const ordered_json& v) {
  if (!v.is_array() || v.size() != 3) throw std::runtime_error("not a 3-element array: " + v.dump());
  return {number_or_nan(v[0]), number_or_nan(v[1]), number_or_nan(v[2])};
}

ReadAnswer parse(std::string_view line) {
  if (line.empty() || line.back() != '\n') throw std::runtime_error("the line does not end in a newline");
  if (line.find('\n') != line.size() - 1) throw std::runtime_error("more than one line");
  const ordered_json j = ordered_json::parse(line);
  if (!j.is_object()) throw std::runtime_error("not an object");
  ReadAnswer a;
  for (const auto& [key, value] : j.items()) a.keys.push_back(key);
  a.frame = j.at("frame").get<int64_t>();
  if (!j.at("timestamp").is_null()) a.timestamp = j.at("timestamp").get<double>();
  for (const ordered_json& b : j.at("boxes")) {
    ReadBox box;
    box.center = triple(b.at("center"));
    box.size = triple(b.at("size"));
    box.euler_zxy = triple(b.at("euler_zxy"));
    box.label = b.at("label").get<std::string>();
    box.label_id = b.at("label_id").get<int64_t>();
    box.score = number_or_nan(b.at("score"));
    if (b.size() != 6) throw std::runtime_error("a box has extra keys: " + b.dump());
    a.boxes.push_back(box);
  }
  for (const auto& [stage, ms] : j.at("latency_ms").items()) a.latency_ms.emplace_back(stage, number_or_nan(ms));
  a.host_bytes = j.at("memory").at("host_bytes").get<uint64_t>();
  a.device_bytes = j.at("memory").at("device_bytes").get<uint64_t>();
  for (const auto& [name, value] : j.at("counters").items()) a.counters[name] = value.get<uint64_t>();
  for (const auto& [key, value] : j.items()) {
    if (key != "frame" && key != "timestamp" && key != "boxes" && key != "latency_ms" &&
        key != "memory" && key != "counters") {
      a.extra_members[key] = value.dump();
    }
  }
  return a;
}

}  // namespace

Expected<ReadAnswer> read_detection_json_line(std::string_view line) {
  try {
    return parse(line);
  } catch (const std::exception& e) {
    return Status::error(StatusCode::kCorruptData, "detection json line: %s", e.what());
  }
}

}  // namespace ep::test
