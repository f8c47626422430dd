#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "embodied/text/pretokenizer.h"

namespace ep::text {
namespace {

std::vector<std::string> split(const std::string& text) {
  std::vector<std::string> out;
  for (size_t pos = 0; pos < text.size();) {
    const size_t n = gpt2_pretoken_length(text, pos);
    out.push_back(text.substr(pos, n));
    pos += n;
  }
  return out;
}

using V = std::vector<std::string>;

TEST(Pretokenizer, WordsKeepTheirLeadingSpace) {
  EXPECT_EQ(split("Hello world"), (V{"Hello", " world"}));
  EXPECT_EQ(split("find the chair"), (V{"find", " the", " chair"}));
}

TEST(Pretokenizer, WhitespaceRunsLeaveTheirLastSpaceToTheNextWord) {
  EXPECT_EQ(split("find  the"), (V{"find", " ", " the"}));
  EXPECT_EQ(split("a\n\nb"), (V{"a", "\n", "\n", "b"}));
  EXPECT_EQ(split("end  "), (V{"end", "  "}));
  EXPECT_EQ(split(" "), (V{" "}));
  EXPECT_EQ(split("\t x"), (V{"\t", " x"}));
  EXPECT_EQ(split("a \n b"), (V{"a", " \n", " b"}));
  EXPECT_EQ(split("\xC2\xA0x"), (V{"\xC2\xA0", "x"}));  // NBSP is \s but not the optional space
}

TEST(Pretokenizer, ContractionsAreCaseSensitive) {
  EXPECT_EQ(split("it's"), (V{"it", "'s"}));
  EXPECT_EQ(split("it'S"), (V{"it", "'", "S"}));
  EXPECT_EQ(split("they're we'll I'd"), (V{"they", "'re", " we", "'ll", " I", "'d"}));
  EXPECT_EQ(split("!'s"), (V{"!'", "s"}));
  EXPECT_EQ(split("'"), (V{"'"}));
}

TEST(Pretokenizer, NumbersAndPunctuationAreTheirOwnRuns) {
  EXPECT_EQ(split("I'm 42!"), (V{"I", "'m", " 42", "!"}));
  EXPECT_EQ(split("3.14"), (V{"3", ".", "14"}));
  EXPECT_EQ(split("  !!! ok"), (V{" ", " !!!", " ok"}));
  EXPECT_EQ(split("v2"), (V{"v", "2"}));
}

TEST(Pretokenizer, NonAsciiFollowsTheUnicodeClasses) {
  EXPECT_EQ(split("caf\xC3\xA9"), (V{"caf\xC3\xA9"}));
  EXPECT_EQ(split("e\xCC\x81"), (V{"e", "\xCC\x81"}));  // combining mark is neither L nor N
  EXPECT_EQ(split(" \xE4\xB8\xAD\xE6\x96\x87"), (V{" \xE4\xB8\xAD\xE6\x96\x87"}));
  EXPECT_EQ(split("\xF0\x9F\x98\x80\xF0\x9F\x98\x80 hi"), (V{"\xF0\x9F\x98\x80\xF0\x9F\x98\x80", " hi"}));
  EXPECT_EQ(split("\xC2\xBD" "1"), (V{"\xC2\xBD" "1"}));  // ½ is N
}

}  // namespace
}  // namespace ep::text
