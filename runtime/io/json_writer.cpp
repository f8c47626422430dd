#include "embodied/io/json_writer.h"

#include <charconv>
#include <cmath>

namespace ep::io {

void JsonWriter::put(char c) {
  if (size_ < out_.size()) {
    out_[size_++] = c;
  } else {
    overflowed_ = true;
  }
}

void JsonWriter::append(std::string_view s) {
  for (char c : s) put(c);
}

// A value inside an array or after a key: a comma before every element but the first.
void JsonWriter::before_value() {
  if (after_key_) {
    after_key_ = false;
    return;
  }
  if (depth_ > 0 && depth_ <= kMaxDepth) {
    if (!first_[depth_ - 1]) put(',');
    first_[depth_ - 1] = false;
  }
}

void JsonWriter::open(char c) {
  before_value();
  put(c);
  if (depth_ < kMaxDepth) {
    first_[depth_] = true;
  } else {
    too_deep_ = true;
  }
  ++depth_;
}

void JsonWriter::close(char c) {
  put(c);
  if (depth_ > 0) --depth_;
}

void JsonWriter::begin_object() { open('{'); }
void JsonWriter::end_object() { close('}'); }
void JsonWriter::begin_array() { open('['); }
void JsonWriter::end_array() { close(']'); }

void JsonWriter::key(std::string_view name) {
  before_value();
  quoted(name);
  put(':');
  after_key_ = true;
}

void JsonWriter::string(std::string_view s) {
  before_value();
  quoted(s);
}

void JsonWriter::quoted(std::string_view s) {
  put('"');
  static constexpr char kHex[] = "0123456789abcdef";
  for (char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    switch (c) {
      case '"': append("\\\""); break;
      case '\\': append("\\\\"); break;
      case '\n': append("\\n"); break;
      case '\r': append("\\r"); break;
      case '\t': append("\\t"); break;
      default:
        if (c < 0x20) {
          append("\\u00");
          put(kHex[c >> 4]);
          put(kHex[c & 0xf]);
        } else {
          put(ch);
        }
    }
  }
  put('"');
}

namespace {
template <typename T>
void write_number(JsonWriter& w, T v) {
  char buffer[40];
  const auto r = std::to_chars(buffer, buffer + sizeof(buffer), v);
  w.append(std::string_view(buffer, size_t(r.ptr - buffer)));
}
}  // namespace

void JsonWriter::number(float v) {
  if (!std::isfinite(v)) return null();
  before_value();
  write_number(*this, v);
}

void JsonWriter::number(double v) {
  if (!std::isfinite(v)) return null();
  before_value();
  write_number(*this, v);
}

void JsonWriter::integer(int64_t v) {
  before_value();
  write_number(*this, v);
}

void JsonWriter::unsigned_integer(uint64_t v) {
  before_value();
  write_number(*this, v);
}

void JsonWriter::null() {
  before_value();
  append("null");
}

void JsonWriter::raw(std::string_view json) {
  before_value();
  append(json);
}

}  // namespace ep::io
