#include "embodied/perception/detection_json.h"

#include <charconv>
#include <cmath>

#include "embodied/io/json_writer.h"
#include "embodied/perception/box_decode.h"

namespace ep::perception {
namespace {

void write_triple(io::JsonWriter& w, const float* v) {
  w.begin_array();
  for (int k = 0; k < 3; ++k) w.number(v[k]);
  w.end_array();
}

void write_label(io::JsonWriter& w, std::span<const std::string_view> names, uint32_t label) {
  if (label < names.size()) return w.string(names[label]);
  char name[32] = "class_";
  const auto r = std::to_chars(name + 6, name + sizeof(name), label);
  w.string(std::string_view(name, size_t(r.ptr - name)));
}

void write_boxes(io::JsonWriter& w, const DetectionAnswer& a) {
  w.begin_array();
  for (size_t i = 0; i < a.labels.size(); ++i) {
    const float* b = a.boxes.data() + i * kBoxDims;
    w.begin_object();
    w.key("center");
    write_triple(w, b);
    w.key("size");
    write_triple(w, b + 3);
    w.key("euler_zxy");
    write_triple(w, b + 6);
    w.key("label");
    write_label(w, a.class_names, a.labels[i]);
    w.key("label_id");
    w.unsigned_integer(a.labels[i]);
    w.key("score");
    w.number(a.scores[i]);
    w.end_object();
  }
  w.end_array();
}

}  // namespace

size_t detection_json_bytes_per_box(size_t longest_class_name) {
  // 77 characters of keys and punctuation (with the comma before the box), 10 numbers of at
  // most 15 characters, a label id of at most 10 digits, and a name escaped to at most 6 bytes
  // per byte; rounded up.
  return 256 + 6 * longest_class_name;
}

Expected<size_t> write_detection_json_line(const DetectionAnswer& a, std::span<char> out) {
  const size_t k = a.labels.size();
  if (a.boxes.size() != k * kBoxDims || a.scores.size() != k) {
    return Status::error(StatusCode::kInvalidArgument,
                         "detection json: %zu labels need %zu box floats and %zu scores, got %zu "
                         "and %zu",
                         k, k * kBoxDims, k, a.boxes.size(), a.scores.size());
  }
  if (out.empty()) {
    return Status(StatusCode::kCapacityExceeded, "detection json: empty output buffer");
  }
  const AnswerCommon common{a.frame,          a.timestamp,      a.latency_ms,    a.host_bytes,
                            a.device_bytes,   a.dropped_frames, a.refused_frames, a.voxel_overflow};
  const NamedCounter own[] = {{"dropped_boxes", a.dropped_boxes}};
  // One byte is kept back for the NUL.
  io::JsonWriter w(out.first(out.size() - 1));
  w.begin_object();
  write_answer_head(w, common);
  w.key("boxes");
  write_boxes(w, a);
  write_answer_tail(w, common, own, a.extra_counters);
  write_answer_members(w, a.extra_members);
  w.end_object();
  if (!finish_answer_line(w, out)) {
    return Status::error(StatusCode::kCapacityExceeded,
                         "detection json: frame %lld with %zu boxes does not fit in %zu bytes",
                         static_cast<long long>(a.frame), k, out.size());
  }
  return w.size();
}

}  // namespace ep::perception
