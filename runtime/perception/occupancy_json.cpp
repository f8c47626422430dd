#include "embodied/perception/occupancy_json.h"

#include <algorithm>

#include "embodied/io/base64.h"
#include "embodied/io/json_writer.h"

namespace ep::perception {

size_t occupancy_json_bytes(size_t cells, std::span<const std::string_view> class_names) {
  size_t n = 4096 + io::base64_size(cells);
  for (std::string_view s : class_names) n += 6 * s.size() + 4;
  return n;
}

Expected<size_t> write_occupancy_json_line(const OccupancyAnswerJson& a, std::span<char> out) {
  const size_t cells = size_t(a.shape[0]) * a.shape[1] * a.shape[2];
  if (a.labels.size() != cells) {
    return Status::error(StatusCode::kInvalidArgument, "occupancy json: %zu labels for a %ux%ux%u grid", a.labels.size(),
                         a.shape[0], a.shape[1], a.shape[2]);
  }
  if (out.empty()) return Status(StatusCode::kCapacityExceeded, "occupancy json: empty output buffer");
  const AnswerCommon common{a.frame,          a.timestamp,      a.latency_ms,    a.host_bytes,
                            a.device_bytes,   a.dropped_frames, a.refused_frames, a.voxel_overflow};
  io::JsonWriter w(out.first(out.size() - 1));
  w.begin_object();
  write_answer_head(w, common);
  w.key("occupancy");
  w.begin_object();
  w.key("shape");
  w.begin_array();
  for (uint32_t s : a.shape) w.unsigned_integer(s);
  w.end_array();
  w.key("origin");
  w.begin_array();
  for (float o : a.origin) w.number(o);
  w.end_array();
  w.key("cell_size");
  w.number(a.cell_size);
  w.key("labels_b64");
  // The base64 text, encoded 768 bytes at a time through a stack buffer.
  w.raw("\"");
  for (size_t i = 0; i < cells; i += 768) {
    char chunk[1024];
    const size_t n = io::base64_encode(a.labels.subspan(i, std::min<size_t>(768, cells - i)), chunk);
    w.append(std::string_view(chunk, n));
  }
  w.append("\"");
  w.key("class_names");
  w.begin_array();
  for (std::string_view s : a.class_names) w.string(s);
  w.end_array();
  w.end_object();
  write_answer_tail(w, common, {}, a.extra_counters);
  write_answer_members(w, a.extra_members);
  w.end_object();
  if (!finish_answer_line(w, out)) {
    return Status::error(StatusCode::kCapacityExceeded, "occupancy json: frame %lld does not fit in %zu bytes",
                         static_cast<long long>(a.frame), out.size());
  }
  return w.size();
}

}  // namespace ep::perception
