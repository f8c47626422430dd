// BpeTokenizer on small hand-made vocabularies, where every expected id can be worked out.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "embodied/core/alloc_stats.h"
#include "embodied/text/bpe_tokenizer.h"
#include "tiny_vocab.h"

namespace ep::text {
namespace {

using test::byte_id;
using Ids = std::vector<int32_t>;

// Tokens 260.. : "ab" "abc" "aa" " a" "bc" "aba" "\xC3\xA9"(é)
const std::vector<std::string> kTokens = {"ab", "abc", "aa", " a", "bc", "aba", "\xC3\xA9"};
constexpr int32_t kAb = 260, kAbc = 261, kAa = 262, kSpaceA = 263, kBc = 264, kAba = 265, kEAcute = 266;

BpeTokenizer make(const std::vector<std::pair<std::string, std::string>>& merges,
                  BpeTokenizer::Options options = {}) {
  const test::TinyVocab v = test::make_tiny_vocab(kTokens, merges);
  auto t = BpeTokenizer::from_bytes(v.vocab(), v.merges(), options);
  EXPECT_TRUE(t.has_value()) << t.status().message();
  return std::move(t).value();
}

Ids encode(BpeTokenizer& t, const std::string& text) {
  TokenIds out;
  Status st = t.encode(text, &out);
  EXPECT_TRUE(st.is_ok()) << st.message();
  return Ids(out.view().begin(), out.view().end());
}

TEST(BpeTokenizer, MergesByRankAndWrapsInBosEos) {
  BpeTokenizer t = make({{"a", "b"}, {"ab", "c"}, {"a", "a"}, {" ", "a"}, {"x", "y"}});
  EXPECT_EQ(t.bos_id(), 0);
  EXPECT_EQ(t.eos_id(), 2);
  EXPECT_EQ(t.pad_id(), 1);
  EXPECT_EQ(t.unk_id(), 3);
  EXPECT_EQ(t.vocab_size(), 267u);
  EXPECT_EQ(encode(t, ""), (Ids{0, 2}));
  EXPECT_EQ(encode(t, "ab"), (Ids{0, kAb, 2}));
  EXPECT_EQ(encode(t, "abc"), (Ids{0, kAbc, 2}));
  EXPECT_EQ(encode(t, "ba"), (Ids{0, byte_id('b'), byte_id('a'), 2}));
  EXPECT_EQ(encode(t, "ab a"), (Ids{0, kAb, kSpaceA, 2}));
  EXPECT_EQ(encode(t, "xy"), (Ids{0, 3, 2}));  // "xy" is a merge result missing from the vocabulary
}

TEST(BpeTokenizer, RepeatedPairsMergeLeftToRightWithoutOverlap) {
  BpeTokenizer t = make({{"a", "a"}});
  EXPECT_EQ(encode(t, "aaa"), (Ids{0, kAa, byte_id('a'), 2}));
  EXPECT_EQ(encode(t, "aaaa"), (Ids{0, kAa, kAa, 2}));
  EXPECT_EQ(encode(t, "aaaaa"), (Ids{0, kAa, kAa, byte_id('a'), 2}));
}

TEST(BpeTokenizer, TheLowestRankWinsWhateverItsPosition) {
  BpeTokenizer bc_first = make({{"b", "c"}, {"a", "b"}});
  EXPECT_EQ(encode(bc_first, "abc"), (Ids{0, byte_id('a'), kBc, 2}));
  BpeTokenizer ab_first = make({{"a", "b"}, {"b", "c"}});
  EXPECT_EQ(encode(ab_first, "abc"), (Ids{0, kAb, byte_id('c'), 2}));
}

TEST(BpeTokenizer, AllOccurrencesOfARankMergeBeforeAnyPairTheyCreate) {
  // GPT-2's loop merges every "a b" before it looks for the lower-ranked "ab a" the first merge
  // created; a merge-one-pair-at-a-time heap would give [aba, b] here.
  BpeTokenizer t = make({{"ab", "a"}, {"a", "b"}});
  EXPECT_EQ(encode(t, "abab"), (Ids{0, kAb, kAb, 2}));
  EXPECT_EQ(encode(t, "aba"), (Ids{0, kAba, 2}));
}

TEST(BpeTokenizer, MergesWhosePartsNeverAppearAreIgnored) {
  BpeTokenizer t = make({{"a", "b"}, {"q", "zz"}});
  EXPECT_EQ(t.merge_count(), 1u);
  EXPECT_EQ(encode(t, "qzz"), (Ids{0, byte_id('q'), byte_id('z'), byte_id('z'), 2}));
}

TEST(BpeTokenizer, KeepsTheFirst254PiecesAndSaysItTruncated) {
  BpeTokenizer t = make({{" ", "a"}});
  std::string exact = "a";
  for (int i = 0; i < 253; ++i) exact += " a";
  TokenIds out;
  ASSERT_TRUE(t.encode(exact, &out).is_ok());
  EXPECT_EQ(out.count, 256u);
  EXPECT_FALSE(out.truncated);
  ASSERT_TRUE(t.encode(exact + " a", &out).is_ok());
  EXPECT_EQ(out.count, 256u);
  EXPECT_TRUE(out.truncated);
  EXPECT_EQ(out.ids[0], 0);
  EXPECT_EQ(out.ids[1], byte_id('a'));
  EXPECT_EQ(out.ids[254], kSpaceA);
  EXPECT_EQ(out.ids[255], 2);
  ASSERT_TRUE(t.encode("short", &out).is_ok());  // the flag does not stick
  EXPECT_FALSE(out.truncated);
}

TEST(BpeTokenizer, InvalidUtf8IsAnErrorNamingTheOffset) {
  BpeTokenizer t = make({});
  TokenIds out;
  Status st = t.encode("abc\xC3(", &out);
  ASSERT_FALSE(st.is_ok());
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(st.message()).find("byte 4"), std::string::npos) << st.message();
  EXPECT_EQ(out.count, 0u);
}

TEST(BpeTokenizer, OverlongPreTokensAreChunkedOnCodePointBoundaries) {
  BpeTokenizer::Options small;
  small.max_word_bytes = 9;
  BpeTokenizer t = make({{"a", "a"}, {"\xC3", "\xA9"}}, small);
  // 10 a's: chunks of 9 and 1 -> aa aa aa aa a | a
  EXPECT_EQ(encode(t, std::string(10, 'a')), (Ids{0, kAa, kAa, kAa, kAa, byte_id('a'), byte_id('a'), 2}));
  // 6 é (12 bytes): the cut moves back from byte 9 to 8, so no é is split.
  std::string e6;
  for (int i = 0; i < 6; ++i) e6 += "\xC3\xA9";
  EXPECT_EQ(encode(t, e6), (Ids{0, kEAcute, kEAcute, kEAcute, kEAcute, kEAcute, kEAcute, 2}));
}

TEST(BpeTokenizer, RefusesBadVocabularies) {
  auto load = [](const std::string& vocab, const std::string& merges) {
    return BpeTokenizer::from_bytes({reinterpret_cast<const uint8_t*>(vocab.data()), vocab.size()},
                                    {reinterpret_cast<const uint8_t*>(merges.data()), merges.size()})
        .status();
  };
  auto expect = [](const Status& st, const char* says) {
    ASSERT_FALSE(st.is_ok()) << says;
    EXPECT_NE(std::string(st.message()).find(says), std::string::npos) << st.message();
  };
  expect(load("{\"<s>\": 0, \"<unk>\": 1}", ""), "<s>, </s> or <unk> is missing");
  expect(load("{\"<s>\": 0, \"</s>\": 1, \"<unk>\": 5}", ""), "id 5 of \"<unk>\" is not below the entry count 3");
  expect(load("{\"<s>\": 0, \"</s>\": 0, \"<unk>\": 1}", ""), "id 0 is used by \"<s>\" and \"</s>\"");
  const test::TinyVocab v = test::make_tiny_vocab({}, {});
  expect(load(v.vocab_json, "a b\n\xE4\xB8\xAD a\n"), "line 2 has a character outside the byte alphabet");
  expect(load(v.vocab_json, "a b\nc d\na b\n"), "line 3 repeats line 1");
  expect(load(v.vocab_json, "a b c\n"), "line 1 is not two tokens");
  Status missing = BpeTokenizer::from_directory("/nonexistent-folder").status();
  EXPECT_EQ(missing.code(), StatusCode::kNotFound);
  EXPECT_NE(std::string(missing.message()).find("vocab.json"), std::string::npos) << missing.message();
  BpeTokenizer::Options tiny;
  tiny.max_word_bytes = 2;
  EXPECT_EQ(BpeTokenizer::from_bytes(v.vocab(), v.merges(), tiny).status().code(), StatusCode::kInvalidArgument);
}

TEST(BpeTokenizer, EncodingAfterStartUpAllocatesNothing) {
  if (!alloc::hooks_installed()) GTEST_SKIP() << "allocation hooks not linked (sanitizer build)";
  alloc::register_project_thread();
  BpeTokenizer t = make({{"a", "b"}, {"ab", "c"}, {"a", "a"}, {" ", "a"}});
  const std::string prompts[] = {"", "abc", "aaaa ab a", std::string(300, 'a'), std::string(50, ' ') + "x",
                                 "caf\xC3\xA9 \xE4\xB8\xAD\xF0\x9F\x98\x80", "bad \xFF utf-8"};
  TokenIds out;
  const alloc::Counts before = alloc::snapshot();
  size_t ids = 0;
  for (int round = 0; round < 200; ++round) {
    for (const std::string& p : prompts) {
      (void)t.encode(p, &out);
      ids += out.count;
    }
  }
  const alloc::Counts spent = alloc::difference(alloc::snapshot(), before);
  EXPECT_EQ(spent.project(), 0u);
  EXPECT_GT(ids, 0u);
}

}  // namespace
}  // namespace ep::text
