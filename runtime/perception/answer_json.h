// The members every answer line has, whatever the task (detection_json.h, occupancy_json.h):
//
//   {"frame":n,"timestamp":t|null, ...the task's own members...,
//    "latency_ms":{"stage":ms,...},
//    "memory":{"host_bytes":n,"device_bytes":n},
//    "counters":{"dropped_frames":n,"refused_frames":n,"voxel_overflow":n,...}, ...}
//
// Kept in one place so the lines of all tasks agree on these keys.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string_view>

#include "embodied/io/json_writer.h"

namespace ep::perception {

struct StageLatency {
  std::string_view stage;
  double ms = 0;
};

struct NamedCounter {
  std::string_view name;
  uint64_t value = 0;
};

// `json` is inserted verbatim as the value of `key`; the caller vouches for its syntax.
struct JsonMember {
  std::string_view key;
  std::string_view json;
};

// The fields behind the common members.
struct AnswerCommon {
  int64_t frame = 0;
  std::optional<double> timestamp;  // empty (or not finite): null
  std::span<const StageLatency> latency_ms;
  uint64_t host_bytes = 0, device_bytes = 0;
  uint64_t dropped_frames = 0, refused_frames = 0, voxel_overflow = 0;
};

// "frame" and "timestamp", the first members of the line's object.
void write_answer_head(io::JsonWriter& w, const AnswerCommon& a);

// "latency_ms", "memory" and "counters": the three fixed counters, then `task_counters` (the
// task's own, always present), then `extra_counters` (the caller's).
void write_answer_tail(io::JsonWriter& w, const AnswerCommon& a, std::span<const NamedCounter> task_counters,
                       std::span<const NamedCounter> extra_counters);

// `members` as key: raw JSON pairs, in order (the caller's top-level additions, e.g. "world").
void write_answer_members(io::JsonWriter& w, std::span<const JsonMember> members);

// Closes the line with '\n' and a NUL after it (not counted; `out` is the writer's buffer with
// one byte more); false when the line did not fit.
bool finish_answer_line(io::JsonWriter& w, std::span<char> out);

}  // namespace ep::perception
