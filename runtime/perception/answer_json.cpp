#include "embodied/perception/answer_json.h"

namespace ep::perception {
namespace {

void write_counters(io::JsonWriter& w, std::span<const NamedCounter> counters) {
  for (const NamedCounter& c : counters) {
    w.key(c.name);
    w.unsigned_integer(c.value);
  }
}

}  // namespace

void write_answer_head(io::JsonWriter& w, const AnswerCommon& a) {
  w.key("frame");
  w.integer(a.frame);
  w.key("timestamp");
  if (a.timestamp) {
    w.number(*a.timestamp);  // not finite: null (JsonWriter)
  } else {
    w.null();
  }
}

void write_answer_tail(io::JsonWriter& w, const AnswerCommon& a, std::span<const NamedCounter> task_counters,
                       std::span<const NamedCounter> extra_counters) {
  w.key("latency_ms");
  w.begin_object();
  for (const StageLatency& s : a.latency_ms) {
    w.key(s.stage);
    w.number(s.ms);
  }
  w.end_object();
  w.key("memory");
  w.begin_object();
  w.key("host_bytes");
  w.unsigned_integer(a.host_bytes);
  w.key("device_bytes");
  w.unsigned_integer(a.device_bytes);
  w.end_object();
  w.key("counters");
  w.begin_object();
  const NamedCounter fixed[] = {{"dropped_frames", a.dropped_frames},
                                {"refused_frames", a.refused_frames},
                                {"voxel_overflow", a.voxel_overflow}};
  write_counters(w, fixed);
  write_counters(w, task_counters);
  write_counters(w, extra_counters);
  w.end_object();
}

bool finish_answer_line(io::JsonWriter& w, std::span<char> out) {
  w.append("\n");
  if (w.overflowed() || w.size() >= out.size()) return false;
  out[w.size()] = '\0';
  return true;
}

void write_answer_members(io::JsonWriter& w, std::span<const JsonMember> members) {
  for (const JsonMember& m : members) {
    w.key(m.key);
    w.raw(m.json);
  }
}

}  // namespace ep::perception
