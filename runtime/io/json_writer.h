// JSON text into a fixed caller buffer, for answers written in the frame loop: no heap, no
// locale (numbers go through std::to_chars), commas placed by the writer.
//
// Floats are written with the shortest digits that read back to the same float32 (doubles: the
// same double), so a reader that parses to double and casts to float gets the value back; NaN
// and infinities have no JSON form and are written as null. Past the buffer's end nothing is
// written and overflowed() turns true; the text is then incomplete.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace ep::io {

class JsonWriter {
 public:
  static constexpr int kMaxDepth = 16;

  explicit JsonWriter(std::span<char> out) : out_(out) {}

  void begin_object();
  void end_object();
  void begin_array();
  void end_array();
  // An object member's key; the next value call is its value.
  void key(std::string_view name);

  void string(std::string_view s);  // escaped: quote, backslash and control characters
  void number(float v);
  void number(double v);
  void integer(int64_t v);
  void unsigned_integer(uint64_t v);
  void null();
  // Pre-formatted JSON inserted as one value, verbatim; the caller vouches for its syntax.
  void raw(std::string_view json);

  // Raw characters with no comma handling (e.g. the final newline).
  void append(std::string_view s);

  size_t size() const { return size_; }
  bool overflowed() const { return overflowed_; }
  // True when every begin_* has had its end_* and no nesting limit was passed.
  bool balanced() const { return depth_ == 0 && !too_deep_; }

 private:
  void before_value();
  void quoted(std::string_view s);
  void open(char c);
  void close(char c);
  void put(char c);

  std::span<char> out_;
  size_t size_ = 0;
  bool overflowed_ = false;
  bool too_deep_ = false;
  int depth_ = 0;
  bool first_[kMaxDepth] = {};
  bool after_key_ = false;
};

}  // namespace ep::io
