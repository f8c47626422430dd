#include "embodied/perception/grounding_json.h"

#include <cstring>

#include "embodied/io/json_writer.h"
#include "embodied/core/utf8.h"

namespace ep::perception {
namespace {

void triple(io::JsonWriter& w, const float* v) {
  w.begin_array();
  for (int k = 0; k < 3; ++k) w.number(v[k]);
  w.end_array();
}

void box_members(io::JsonWriter& w, const GroundingBox& b) {
  w.key("center");
  triple(w, b.box.data());
  w.key("size");
  triple(w, b.box.data() + 3);
  w.key("euler_zxy");
  triple(w, b.box.data() + 6);
}

// Valid UTF-8 unchanged; each byte that starts no valid sequence becomes U+FFFD.
Expected<std::string_view> sanitise(std::string_view s, std::span<char> scratch) {
  if (validate_utf8(s).is_ok()) return s;
  size_t n = 0;
  size_t i = 0;
  while (i < s.size()) {
    size_t len = 0;
    for (size_t l = 1; l <= 4 && i + l <= s.size(); ++l) {
      if (validate_utf8(s.substr(i, l)).is_ok()) {
        len = l;
        break;
      }
    }
    const char* src = len ? s.data() + i : "\xef\xbf\xbd";
    const size_t w = len ? len : 3;
    if (n + w > scratch.size()) return Status(StatusCode::kCapacityExceeded, "grounding json: prompt scratch too small");
    std::memcpy(scratch.data() + n, src, w);
    n += w;
    i += len ? len : 1;
  }
  return std::string_view(scratch.data(), n);
}

}  // namespace

size_t grounding_json_bytes(size_t prompt_bytes, size_t error_bytes, uint32_t top_k) {
  // Prompt escaped (at most 6 bytes per byte), 256 ids of at most 6 characters, boxes of 9
  // numbers (15 characters each) with keys, latencies; rounded up.
  return 6 * prompt_bytes + 6 * error_bytes + 256 * 7 + (size_t(top_k) + 1) * 256 + 512;
}

Expected<size_t> write_grounding_json(std::span<const GroundingPromptAnswer> prompts, std::span<char> scratch,
                                      std::span<char> out) {
  io::JsonWriter w(out);
  w.begin_array();
  for (const GroundingPromptAnswer& p : prompts) {
    EP_ASSIGN_OR_RETURN(std::string_view text, sanitise(p.prompt, scratch));
    w.begin_object();
    w.key("prompt");
    w.string(text);
    const GroundingResult* r = p.result;
    w.key("tokens");
    w.begin_array();
    if (r) {
      for (int32_t id : r->tokens) w.integer(id);
    }
    w.end_array();
    w.key("box");
    if (r && r->found) {
      w.begin_object();
      box_members(w, r->best);
      w.end_object();
      w.key("score");
      w.number(r->best.score);
    } else {
      w.null();
      w.key("score");
      w.null();
    }
    w.key("topk");
    w.begin_array();
    if (r) {
      for (const GroundingBox& b : r->next) {
        w.begin_object();
        box_members(w, b);
        w.key("score");
        w.number(b.score);
        w.end_object();
      }
    }
    w.end_array();
    w.key("truncated");
    w.raw(r && r->truncated ? "true" : "false");
    if (r) {
      w.key("latency_ms");
      w.begin_object();
      w.key("tokenizer");
      w.number(r->tokenizer_ms);
      w.key("text_encoder");
      w.number(r->text_encoder_ms);
      w.key("decoder");
      w.number(r->decoder_ms);
      w.key("host");
      w.number(r->host_ms);
      w.end_object();
    } else {
      w.key("error");
      EP_ASSIGN_OR_RETURN(std::string_view err, sanitise(p.error, scratch));
      w.string(err);
    }
    w.end_object();
  }
  w.end_array();
  if (w.overflowed()) return Status(StatusCode::kCapacityExceeded, "grounding json: the answer does not fit");
  return w.size();
}

}  // namespace ep::perception
