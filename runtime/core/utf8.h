// Strict UTF-8: validation of untrusted text (model files, vocabularies, prompts), and decoding
// of text already validated.
//
// Strict means what Python's and the Unicode standard's decoders accept: no overlong forms, no
// surrogates (U+D800..U+DFFF), nothing above U+10FFFF, no truncated sequences.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "embodied/core/status.h"

namespace ep {

struct CodePoint {
  char32_t value = 0;
  uint8_t length = 0;  // bytes, 1..4
};

// kInvalidArgument naming the byte offset and the defect of the first bad sequence.
Status validate_utf8(std::string_view bytes);

// Decodes the code point starting at `pos` of `text`, which must be valid UTF-8 (validated
// first) with pos < text.size() on a code point boundary.
CodePoint decode_utf8_at(std::string_view text, size_t pos);

// Writes the UTF-8 form of a scalar value (not a surrogate, <= U+10FFFF) to out; returns its
// length, or 0 for a value that has none.
size_t encode_utf8(char32_t cp, char out[4]);

}  // namespace ep
