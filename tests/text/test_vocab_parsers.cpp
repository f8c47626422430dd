#include <gtest/gtest.h>

#include <string>

#include "embodied/text/merges_txt.h"
#include "embodied/text/vocab_json.h"

namespace ep::text {
namespace {

void expect_error(const Status& st, const char* says) {
  ASSERT_FALSE(st.is_ok()) << says;
  EXPECT_EQ(st.code(), StatusCode::kCorruptData);
  EXPECT_NE(std::string(st.message()).find(says), std::string::npos) << st.message();
}

TEST(VocabJson, ResolvesEveryEscapeAndSurrogatePairs) {
  auto v = parse_vocab_json(
      " {\"a\": 0, \"\\u00e9\":1,\"\\ud83d\\ude00\" : 2, \"\\\"\\\\\\/\\b\\f\\n\\r\\t\": 3,\n"
      "  \"\xC4\xA0the\": 4, \"\\u0120x\": 5} ");
  ASSERT_TRUE(v.has_value()) << v.status().message();
  ASSERT_EQ(v->size(), 6u);
  EXPECT_EQ((*v)[0].key, "a");
  EXPECT_EQ((*v)[1].key, "\xC3\xA9");
  EXPECT_EQ((*v)[2].key, "\xF0\x9F\x98\x80");
  EXPECT_EQ((*v)[3].key, "\"\\/\b\f\n\r\t");
  EXPECT_EQ((*v)[4].key, "\xC4\xA0the");
  EXPECT_EQ((*v)[5].key, "\xC4\xA0x");
  EXPECT_EQ((*v)[5].id, 5);
  auto empty = parse_vocab_json("{}");
  ASSERT_TRUE(empty.has_value());
  EXPECT_TRUE(empty->empty());
}

TEST(VocabJson, RefusesMalformedInputWithTheByteOffset) {
  expect_error(parse_vocab_json("{\"\\udc00\": 1}").status(), "lone low surrogate");
  expect_error(parse_vocab_json("{\"\\ud800x\": 1}").status(), "high surrogate not followed");
  expect_error(parse_vocab_json("{\"\\ud800\\u0041\": 1}").status(), "not followed by a low surrogate");
  expect_error(parse_vocab_json("{\"\\u12g4\": 1}").status(), "bad hex digit");
  expect_error(parse_vocab_json("{\"\\q\": 1}").status(), "unknown escape");
  expect_error(parse_vocab_json("{\"a\" 1}").status(), "expected ':' after a key at byte 5");
  expect_error(parse_vocab_json("{\"a\": -1}").status(), "non-negative integer");
  expect_error(parse_vocab_json("{\"a\": 1.5}").status(), "not an integer");
  expect_error(parse_vocab_json("{\"a\": 01}").status(), "leading zero");
  expect_error(parse_vocab_json("{\"a\": 2147483648}").status(), "above 2^31");
  expect_error(parse_vocab_json("{\"a\": 1, \"a\": 2}").status(), "duplicate key at byte 9");
  expect_error(parse_vocab_json("{\"\xFF\": 1}").status(), "invalid UTF-8");
  expect_error(parse_vocab_json("{\"a\nb\": 1}").status(), "control character");
  expect_error(parse_vocab_json("{\"abc").status(), "string not closed");
  expect_error(parse_vocab_json("{\"a\": {}}").status(), "non-negative integer");
  expect_error(parse_vocab_json("{\"a\": 1} x").status(), "unexpected bytes after the object");
  expect_error(parse_vocab_json("[1]").status(), "expected '{'");
  expect_error(parse_vocab_json("{\"a\": 1,}").status(), "expected '\"'");
  expect_error(parse_vocab_json("").status(), "expected '{'");
}

TEST(MergesTxt, SkipsTheVersionLineAndBlankLinesAndAcceptsCrLf) {
  auto m = parse_merges_txt("#version: 0.2\n\xC4\xA0 t\r\nh e\n\n");
  ASSERT_TRUE(m.has_value()) << m.status().message();
  ASSERT_EQ(m->size(), 2u);
  EXPECT_EQ((*m)[0].left, "\xC4\xA0");
  EXPECT_EQ((*m)[0].right, "t");
  EXPECT_EQ((*m)[1].left, "h");
  EXPECT_EQ((*m)[1].line, 3u);
  auto no_header = parse_merges_txt("a b");
  ASSERT_TRUE(no_header.has_value());
  EXPECT_EQ(no_header->size(), 1u);
}

TEST(MergesTxt, RefusesLinesThatAreNotTwoTokensWithTheLineNumber) {
  expect_error(parse_merges_txt("#version: 0.2\na b c\n").status(), "line 2");
  expect_error(parse_merges_txt("ab\n").status(), "line 1");
  expect_error(parse_merges_txt("a  b\n").status(), "line 1");
  expect_error(parse_merges_txt("a b\n b\n").status(), "line 2");
  expect_error(parse_merges_txt("a b\nb \n").status(), "line 2");
  Status bad = parse_merges_txt("a \xC3\n").status();
  ASSERT_FALSE(bad.is_ok());
  EXPECT_NE(std::string(bad.message()).find("merges.txt: invalid UTF-8 at byte 3"), std::string::npos)
      << bad.message();
}

}  // namespace
}  // namespace ep::text
