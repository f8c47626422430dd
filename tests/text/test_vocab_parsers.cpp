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

// The same, and the message ends naming the byte offset.
void expect_error(const Status& st, const char* says, size_t at) {
  expect_error(st, says);
  const std::string m = st.message(), end = " at byte " + std::to_string(at);
  EXPECT_TRUE(m.size() >= end.size() && m.compare(m.size() - end.size(), end.size(), end) == 0) << m << " / " << end;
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
  // JSON syntax, as the JSON parser words it, at the byte where it stopped.
  expect_error(parse_vocab_json("{\"\\udc00\": 1}").status(), "surrogate U+DC00..U+DFFF must follow U+D800..U+DBFF");
  expect_error(parse_vocab_json("{\"\\ud800x\": 1}").status(), "must be followed by U+DC00..U+DFFF");
  expect_error(parse_vocab_json("{\"\\ud800\\u0041\": 1}").status(), "must be followed by U+DC00..U+DFFF");
  expect_error(parse_vocab_json("{\"\\u12g4\": 1}").status(), "must be followed by 4 hex digits", 6);
  expect_error(parse_vocab_json("{\"\\q\": 1}").status(), "forbidden character after backslash", 3);
  expect_error(parse_vocab_json("{\"a\" 1}").status(), "unexpected number literal; expected ':' at byte 5");
  expect_error(parse_vocab_json("{\"a\": 01}").status(), "unexpected number literal; expected '}' at byte 7");
  expect_error(parse_vocab_json("{\"\xFF\": 1}").status(), "ill-formed UTF-8 byte", 2);
  expect_error(parse_vocab_json("{\"\xC0\xAF\": 1}").status(), "ill-formed UTF-8 byte");       // overlong '/'
  expect_error(parse_vocab_json("{\"\xED\xA0\x80\": 1}").status(), "ill-formed UTF-8 byte");   // a surrogate
  expect_error(parse_vocab_json("{\"a\nb\": 1}").status(), "control character U+000A (LF) must be escaped", 3);
  expect_error(parse_vocab_json("{\"abc").status(), "missing closing quote", 5);
  expect_error(parse_vocab_json("{\"a\": 1,}").status(), "unexpected '}'; expected string literal at byte 8");
  // What a vocabulary must be, in its own words.
  expect_error(parse_vocab_json("{\"a\": -1}").status(), "expected a non-negative integer id at byte 6");
  expect_error(parse_vocab_json("{\"a\": 1.5}").status(), "id is not an integer at byte 6");
  expect_error(parse_vocab_json("{\"a\": 1e3}").status(), "id is not an integer");
  expect_error(parse_vocab_json("{\"a\": 2147483648}").status(), "id above 2^31 - 1 at byte 6");
  expect_error(parse_vocab_json("{\"a\": 99999999999999999999999}").status(), "id above 2^31 - 1");
  expect_error(parse_vocab_json("{\"a\": 1, \"a\": 2}").status(), "duplicate key at byte 9");
  expect_error(parse_vocab_json("{\"a\\\"\": 1, \"a\\u0022\": 2}").status(), "duplicate key at byte 11");
  expect_error(parse_vocab_json("{\"a\": {}}").status(), "expected a non-negative integer id at byte 6");
  expect_error(parse_vocab_json("{\"a\":\"1\"}").status(), "expected a non-negative integer id at byte 5");
  expect_error(parse_vocab_json("{\"a\": true}").status(), "expected a non-negative integer id");
  expect_error(parse_vocab_json("{\"a\": 1} x").status(), "unexpected bytes after the object at byte 9");
  expect_error(parse_vocab_json("{\"a\": 1} {}").status(), "unexpected bytes after the object");
  expect_error(parse_vocab_json("  [1]").status(), "expected '{' to open the object at byte 2");
  expect_error(parse_vocab_json("7").status(), "expected '{' to open the object");
  expect_error(parse_vocab_json("").status(), "expected '{' to open the object at byte 0");
  EXPECT_EQ(parse_vocab_json("{\"a\": 2147483647}")->at(0).id, 2147483647);
}

TEST(VocabJson, HostileNestingStopsAtTheFirstInnerValue) {
  // A value that opens a million arrays or objects is refused where it starts: nothing of it
  // is held, and no exception leaves the parser.
  for (const char open : {'[', '{'}) {
    std::string deep = "{\"a\": " + std::string(1 << 20, open);
    expect_error(parse_vocab_json(deep).status(), "expected a non-negative integer id at byte 6");
  }
  expect_error(parse_vocab_json(std::string(1 << 20, '[')).status(), "expected '{' to open the object at byte 0");
  // An error message never carries the input's bytes, however long the string it stopped in.
  const std::string long_key = "{\"" + std::string(1 << 16, 'k') + "\x01\": 1}";
  auto st = parse_vocab_json(long_key).status();
  expect_error(st, "control character U+0001");
  EXPECT_LT(std::string(st.message()).size(), 200u) << st.message();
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
