// Small, exception-free helpers for the text files of recorded sequences (intrinsics, poses,
// trajectories, index lists): lines, whitespace-separated fields and numbers via from_chars.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

#include "embodied/core/status.h"

namespace ep::drivers::text {

// Yields the lines of a text (without '\n' or a trailing '\r'), counting from 1.
class LineReader {
 public:
  explicit LineReader(std::string_view text) : rest_(text) {}
  bool next(std::string_view* line);
  size_t line_number() const { return line_; }

 private:
  std::string_view rest_;
  size_t line_ = 0;
  bool done_ = false;
};

// Space, tab or comma separated fields of a line.
class FieldReader {
 public:
  explicit FieldReader(std::string_view line) : rest_(line) {}
  bool next(std::string_view* field);

 private:
  std::string_view rest_;
};

std::string_view trim(std::string_view s);
bool is_blank_or_comment(std::string_view line);  // empty, whitespace or starting with '#'

// Whole-field parse; false on trailing garbage, overflow or an empty field.
bool parse_double(std::string_view field, double* out);
bool parse_int64(std::string_view field, long long* out);

// Parses all fields of `line` as numbers into out[0..max); *count receives how many there were
// (may exceed max, in which case false is returned).
bool parse_numbers(std::string_view line, double* out, int max, int* count);

// Reads a whole (small) text file at open time; kNotFound / kIoError / kCapacityExceeded
// beyond max_bytes.
Expected<std::string> read_text_file(const std::string& path, size_t max_bytes = 64u << 20);

}  // namespace ep::drivers::text
