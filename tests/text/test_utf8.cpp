#include <gtest/gtest.h>

#include <string>

#include "embodied/core/utf8.h"

namespace ep::text {
namespace {

using namespace std::string_literals;

TEST(Utf8, AcceptsEveryEncodingLengthAndItsBoundaries) {
  for (const std::string& s : {""s, "plain ascii"s, "\x7F"s, "\xC2\x80"s, "\xDF\xBF"s, "\xE0\xA0\x80"s,
                               "\xED\x9F\xBF"s, "\xEE\x80\x80"s, "\xEF\xBF\xBF"s, "\xF0\x90\x80\x80"s,
                               "\xF4\x8F\xBF\xBF"s, "caf\xC3\xA9 \xE4\xB8\xAD \xF0\x9F\x98\x80"s, "nul\0inside"s}) {
    EXPECT_TRUE(validate_utf8(s).is_ok()) << s;
  }
}

TEST(Utf8, RefusesEachDefectNamingItsByteOffset) {
  struct Case {
    std::string bytes;
    const char* says;
  };
  const Case cases[] = {
      {"ab\x80", "byte 2: 0x80 cannot start"},           // lone continuation
      {"\xC0\xAF", "byte 0: 0xC0 cannot start"},         // overlong 2-byte lead
      {"\xE0\x80\xAF", "byte 0: overlong"},              // overlong 3-byte
      {"x\xF0\x80\x80\xAF", "byte 1: overlong"},         // overlong 4-byte
      {"\xED\xA0\x80", "surrogate U+D800"},              // surrogate
      {"\xF4\x90\x80\x80", "above U+10FFFF"},            // beyond Unicode
      {"\xF5\x80\x80\x80", "0xF5 cannot start"},         // impossible lead
      {"abc\xE4\xB8", "byte 3: sequence of 3 bytes cut off"},
      {"\xC3(", "byte 1: 0x28 is not a continuation"},
      {"\xFF", "0xFF cannot start"},
  };
  for (const Case& c : cases) {
    Status st = validate_utf8(c.bytes);
    ASSERT_FALSE(st.is_ok()) << c.says;
    EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(std::string(st.message()).find(c.says), std::string::npos) << st.message();
  }
}

TEST(Utf8, EncodeAndDecodeRoundTripEveryScalarValue) {
  char buf[4];
  for (char32_t cp = 0; cp <= 0x10FFFF; ++cp) {
    const size_t n = encode_utf8(cp, buf);
    if (cp >= 0xD800 && cp <= 0xDFFF) {
      ASSERT_EQ(n, 0u);
      continue;
    }
    const std::string s(buf, n);
    ASSERT_TRUE(validate_utf8(s).is_ok()) << static_cast<unsigned>(cp);
    const CodePoint c = decode_utf8_at(s, 0);
    ASSERT_EQ(c.value, cp);
    ASSERT_EQ(c.length, n);
  }
  EXPECT_EQ(encode_utf8(0x110000, buf), 0u);
}

}  // namespace
}  // namespace ep::text
