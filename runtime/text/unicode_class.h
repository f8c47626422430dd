// The character classes of the GPT-2 pre-tokenisation pattern, for every code point:
// \p{L} (general category L*), \p{N} (N*), \s (the Unicode White_Space property) and the rest.
//
// Letters and numbers come from a generated range table (unicode_class_table.inc, written by
// tools/text/gen_unicode_table.py) rather than ICU: the table is 8 KB of constant data with no
// run-time library, cannot allocate, and is built from the same Unicode data as the Python
// reference tokenizer, so the two agree on every code point by construction. White_Space is
// 25 code points, stable since Unicode 6.3, and written out by hand.
#pragma once

#include <cstdint>

namespace ep::text {

enum class CharClass : uint8_t { kOther = 0, kLetter = 1, kNumber = 2, kWhitespace = 3 };

CharClass char_class(char32_t cp);
bool is_white_space(char32_t cp);

// The Unicode version the letter and number table was generated from ("14.0.0").
const char* unicode_table_version();

}  // namespace ep::text
