// One detection answer as one JSON line, the `embodied run --task detect --out` format:
//
//   {"frame":3,"timestamp":null,
//    "boxes":[{"center":[x,y,z],"size":[dx,dy,dz],"euler_zxy":[a,b,g],"label":"chair",
//              "label_id":7,"score":0.5},...],
//    "latency_ms":{"stage":ms,...},
//    "memory":{"host_bytes":n,"device_bytes":n},
//    "counters":{"dropped_frames":n,"refused_frames":n,"voxel_overflow":n,"dropped_boxes":n,...},
//    ...extra members}\n
//
// Written into a caller buffer (no heap); numbers round-trip float32 (io/json_writer.h), NaN
// and infinities are null. A label without a name is written "class_<id>", as the reference
// does. The frame, timestamp, latency, memory and counters members are every task's
// (perception/answer_json.h). Later tasks add top-level members (e.g. "occupancy", "grounding") as pre-formatted JSON.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>

#include "embodied/core/status.h"
#include "embodied/perception/answer_json.h"

namespace ep::perception {

struct DetectionAnswer {
  int64_t frame = 0;
  std::optional<double> timestamp;  // empty (or not finite): null

  // The NMS output (rotated_nms.h): boxes [K][9], labels [K], scores [K].
  std::span<const float> boxes;
  std::span<const uint32_t> labels;
  std::span<const float> scores;
  std::span<const std::string_view> class_names;  // indexed by label

  std::span<const StageLatency> latency_ms;
  uint64_t host_bytes = 0;
  uint64_t device_bytes = 0;

  uint64_t dropped_frames = 0;
  uint64_t refused_frames = 0;
  uint64_t voxel_overflow = 0;
  uint64_t dropped_boxes = 0;  // NmsSummary::dropped: boxes left out by the output limit
  std::span<const NamedCounter> extra_counters;

  std::span<const JsonMember> extra_members;  // after "counters", in this order
};

// The most bytes one box adds to a line whose class names are at most `longest_class_name`
// bytes long (for sizing the line buffer at start-up); the rest of a line is a few hundred
// bytes plus the latency stages, extra counters and extra members.
size_t detection_json_bytes_per_box(size_t longest_class_name);

// Writes the line, '\n' included, and a terminating NUL after it (not counted); returns the
// line's length. kInvalidArgument when the box spans disagree, kCapacityExceeded when the line
// (plus the NUL) does not fit in `out`.
Expected<size_t> write_detection_json_line(const DetectionAnswer& answer, std::span<char> out);

}  // namespace ep::perception
