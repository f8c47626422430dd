// One occupancy answer as one JSON line, the `embodied run --task occupancy --out` format:
//
//   {"frame":3,"timestamp":null,
//    "occupancy":{"shape":[40,40,16],"origin":[-3.2,-3.2,-0.78],"cell_size":0.16,
//                 "labels_b64":"...","class_names":["empty","floor",...]},
//    "latency_ms":{"stage":ms,...},
//    "memory":{"host_bytes":n,"device_bytes":n},
//    "counters":{"dropped_frames":n,"refused_frames":n,"voxel_overflow":n,...}}\n
//
// labels_b64 is base64 of the uint8 labels in [x][y][z] order, z fastest. Written into a caller
// buffer (no heap); the frame, timestamp, latency, memory and counters members are every
// task's (perception/answer_json.h).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>

#include "embodied/core/status.h"
#include "embodied/perception/detection_json.h"

namespace ep::perception {

struct OccupancyAnswerJson {
  int64_t frame = 0;
  std::optional<double> timestamp;
  std::array<uint32_t, 3> shape = {40, 40, 16};
  std::array<float, 3> origin = {-3.2f, -3.2f, -0.78f};
  float cell_size = 0.16f;
  std::span<const uint8_t> labels;                 // shape[0] * shape[1] * shape[2]
  std::span<const std::string_view> class_names;
  std::span<const StageLatency> latency_ms;
  uint64_t host_bytes = 0, device_bytes = 0;
  uint64_t dropped_frames = 0, refused_frames = 0, voxel_overflow = 0;
  std::span<const NamedCounter> extra_counters;
  std::span<const JsonMember> extra_members;  // after "counters", in this order
};

// Bytes one line can need (for sizing the buffer at start-up).
size_t occupancy_json_bytes(size_t cells, std::span<const std::string_view> class_names);

// Writes the line, '\n' included, and a NUL after it (not counted); returns the line's length.
Expected<size_t> write_occupancy_json_line(const OccupancyAnswerJson& a, std::span<char> out);

}  // namespace ep::perception
