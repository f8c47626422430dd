#include <gtest/gtest.h>

#include <string>

#include "embodied/text/unicode_class.h"

namespace ep::text {
namespace {

TEST(UnicodeClass, LettersNumbersWhiteSpaceAndTheRest) {
  const struct {
    char32_t cp;
    CharClass cls;
  } cases[] = {
      {U'a', CharClass::kLetter},      {U'Z', CharClass::kLetter},      {U'5', CharClass::kNumber},
      {U' ', CharClass::kWhitespace},  {U'\t', CharClass::kWhitespace}, {U'\'', CharClass::kOther},
      {0x00E9, CharClass::kLetter},    // é (Ll)
      {0x01C5, CharClass::kLetter},    // ǅ (Lt)
      {0x02B0, CharClass::kLetter},    // ʰ (Lm)
      {0x4E2D, CharClass::kLetter},    // 中 (Lo)
      {0x1D4D0, CharClass::kLetter},   // mathematical bold script capital A
      {0x0661, CharClass::kNumber},    // Arabic-Indic one (Nd)
      {0x2167, CharClass::kNumber},    // Roman numeral eight (Nl)
      {0x00BD, CharClass::kNumber},    // ½ (No)
      {0x2460, CharClass::kNumber},    // circled one (No)
      {0x0301, CharClass::kOther},     // combining acute (Mn)
      {0x1F600, CharClass::kOther},    // emoji (So)
      {0x200B, CharClass::kOther},     // zero width space is not White_Space
      {0xFEFF, CharClass::kOther},     // nor is the byte order mark
      {0x001C, CharClass::kOther},     // nor the information separators Python's isspace() takes
      {0x0085, CharClass::kWhitespace}, {0x00A0, CharClass::kWhitespace}, {0x1680, CharClass::kWhitespace},
      {0x2000, CharClass::kWhitespace}, {0x200A, CharClass::kWhitespace}, {0x2028, CharClass::kWhitespace},
      {0x202F, CharClass::kWhitespace}, {0x3000, CharClass::kWhitespace},
      {0x0378, CharClass::kOther},     // unassigned
      {0xE000, CharClass::kOther},     // private use
      {0x10FFFF, CharClass::kOther},
  };
  for (const auto& c : cases) {
    EXPECT_EQ(char_class(c.cp), c.cls) << std::hex << static_cast<unsigned>(c.cp);
  }
}

TEST(UnicodeClass, WhiteSpaceIsExactlyTheTwentyFiveCodePoints) {
  int count = 0;
  for (char32_t cp = 0; cp <= 0x10FFFF; ++cp) count += is_white_space(cp);
  EXPECT_EQ(count, 25);
}

TEST(UnicodeClass, TableNamesItsVersion) { EXPECT_EQ(std::string(unicode_table_version()), "14.0.0"); }

}  // namespace
}  // namespace ep::text
