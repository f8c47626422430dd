#include "embodied/text/byte_unicode.h"

#include <array>

namespace ep::text {
namespace {

constexpr bool stands_for_itself(int b) {
  return (b >= '!' && b <= '~') || (b >= 0xA1 && b <= 0xAC) || (b >= 0xAE && b <= 0xFF);
}

constexpr std::array<char32_t, 256> make_table() {
  std::array<char32_t, 256> t{};
  char32_t next = 256;
  for (int b = 0; b < 256; ++b) t[b] = stands_for_itself(b) ? static_cast<char32_t>(b) : next++;
  return t;
}
constexpr std::array<char32_t, 256> kByteToUnicode = make_table();

// The alphabet lies within U+0021..U+0143.
constexpr char32_t kLimit = 0x144;
constexpr std::array<int16_t, kLimit> make_inverse() {
  std::array<int16_t, kLimit> t{};
  for (auto& v : t) v = -1;
  for (int b = 0; b < 256; ++b) t[kByteToUnicode[b]] = static_cast<int16_t>(b);
  return t;
}
constexpr std::array<int16_t, kLimit> kUnicodeToByte = make_inverse();

}  // namespace

char32_t byte_to_unicode(uint8_t byte) { return kByteToUnicode[byte]; }

int unicode_to_byte(char32_t cp) { return cp < kLimit ? kUnicodeToByte[cp] : -1; }

}  // namespace ep::text
