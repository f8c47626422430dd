// GPT-2 pre-tokenisation, written out by hand over code points. The pattern is
//   's|'t|'re|'ve|'m|'ll|'d| ?\p{L}+| ?\p{N}+| ?[^\s\p{L}\p{N}]+|\s+(?!\S)|\s+
// applied as a left-to-right scan, each match starting where the previous one ended.
#pragma once

#include <cstddef>
#include <string_view>

namespace ep::text {

// Length in bytes of the pre-token that starts at byte `pos` of `text`. `text` must be valid
// UTF-8 and pos < text.size() on a code point boundary; the result is at least 1 and ends on a
// code point boundary. Allocation-free.
size_t gpt2_pretoken_length(std::string_view text, size_t pos);

}  // namespace ep::text
