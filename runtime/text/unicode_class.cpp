#include "embodied/text/unicode_class.h"

#include <array>
#include <cstddef>

namespace ep::text {
namespace {

struct Range {
  uint32_t first;
  uint32_t last;
  uint8_t cls;  // 1 letter, 2 number
};

constexpr Range kRanges[] = {
#include "embodied/text/unicode_class_table.inc"
};

constexpr std::array<CharClass, 128> make_ascii_classes() {
  std::array<CharClass, 128> t{};
  for (int c = 0; c < 128; ++c) {
    if ((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z')) t[c] = CharClass::kLetter;
    else if (c >= '0' && c <= '9') t[c] = CharClass::kNumber;
    else if (c == ' ' || (c >= 0x09 && c <= 0x0D)) t[c] = CharClass::kWhitespace;
    else t[c] = CharClass::kOther;
  }
  return t;
}
constexpr std::array<CharClass, 128> kAscii = make_ascii_classes();

}  // namespace

bool is_white_space(char32_t cp) {
  switch (cp) {
    case 0x0009: case 0x000A: case 0x000B: case 0x000C: case 0x000D: case 0x0020:
    case 0x0085: case 0x00A0: case 0x1680: case 0x2028: case 0x2029: case 0x202F:
    case 0x205F: case 0x3000:
      return true;
    default:
      return cp >= 0x2000 && cp <= 0x200A;
  }
}

CharClass char_class(char32_t cp) {
  if (cp < 128) return kAscii[cp];
  if (is_white_space(cp)) return CharClass::kWhitespace;
  // Binary search for the last range starting at or before cp.
  size_t lo = 0, hi = sizeof(kRanges) / sizeof(kRanges[0]);
  while (lo < hi) {
    const size_t mid = (lo + hi) / 2;
    if (kRanges[mid].first <= cp) lo = mid + 1;
    else hi = mid;
  }
  if (lo == 0) return CharClass::kOther;
  const Range& r = kRanges[lo - 1];
  return cp <= r.last ? static_cast<CharClass>(r.cls) : CharClass::kOther;
}

const char* unicode_table_version() { return EP_UNICODE_TABLE_VERSION; }

}  // namespace ep::text
