#include "embodied/text/pretokenizer.h"

#include "embodied/text/unicode_class.h"
#include "embodied/core/utf8.h"

namespace ep::text {
namespace {

// End of the run of code points of class `cls` starting at `pos`.
size_t run_end(std::string_view text, size_t pos, CharClass cls) {
  while (pos < text.size()) {
    const CodePoint c = decode_utf8_at(text, pos);
    if (char_class(c.value) != cls) break;
    pos += c.length;
  }
  return pos;
}

// 's 't 're 've 'm 'll 'd (case-sensitive, as in the pattern); 0 when none starts at pos.
size_t contraction_length(std::string_view text, size_t pos) {
  if (text[pos] != '\'' || pos + 1 >= text.size()) return 0;
  const char a = text[pos + 1];
  if (a == 's' || a == 't' || a == 'm' || a == 'd') return 2;
  if (pos + 2 >= text.size()) return 0;
  const char b = text[pos + 2];
  if ((a == 'r' && b == 'e') || (a == 'v' && b == 'e') || (a == 'l' && b == 'l')) return 3;
  return 0;
}

}  // namespace

size_t gpt2_pretoken_length(std::string_view text, size_t pos) {
  if (const size_t n = contraction_length(text, pos)) return n;

  const CodePoint first = decode_utf8_at(text, pos);
  CharClass cls = char_class(first.value);
  // " ?X+" for X in letters, numbers, other: one optional U+0020 before the run.
  if (first.value == U' ' && pos + 1 < text.size()) {
    const CharClass next = char_class(decode_utf8_at(text, pos + 1).value);
    if (next != CharClass::kWhitespace) return run_end(text, pos + 1, next) - pos;
  }
  if (cls != CharClass::kWhitespace) return run_end(text, pos, cls) - pos;

  // "\s+(?!\S)" then "\s+": a whitespace run that reaches the end is taken whole; otherwise its
  // last code point is left to start the next pre-token (so " word" keeps its space), unless
  // the run is that one code point.
  size_t last_start = pos;
  size_t end = pos;
  while (end < text.size()) {
    const CodePoint c = decode_utf8_at(text, end);
    if (char_class(c.value) != CharClass::kWhitespace) break;
    last_start = end;
    end += c.length;
  }
  if (end == text.size() || last_start == pos) return end - pos;
  return last_start - pos;
}

}  // namespace ep::text
