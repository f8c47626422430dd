// BpeTokenizer on the published roberta-base vocabulary (skipped when the files are absent).
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "embodied/core/alloc_stats.h"
#include "embodied/text/bpe_tokenizer.h"

namespace ep::text {
namespace {

using Ids = std::vector<int32_t>;

std::string roberta_dir() {
  const char* src = std::getenv("EP_SOURCE_DIR");
  return std::string(src ? src : EP_REPOSITORY_ROOT) + "/../shared/data/roberta-base";
}

class Roberta : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto t = BpeTokenizer::from_directory(roberta_dir());
    if (t) tokenizer_ = new BpeTokenizer(std::move(t).value());
    else load_error_ = t.status().message();
  }
  static void TearDownTestSuite() {
    delete tokenizer_;
    tokenizer_ = nullptr;
  }
  void SetUp() override {
    if (!tokenizer_) GTEST_SKIP() << "roberta-base vocabulary not available: " << load_error_;
  }
  Ids encode(const std::string& text, bool* truncated = nullptr) {
    TokenIds out;
    Status st = tokenizer_->encode(text, &out);
    EXPECT_TRUE(st.is_ok()) << st.message();
    if (truncated) *truncated = out.truncated;
    return Ids(out.view().begin(), out.view().end());
  }
  static BpeTokenizer* tokenizer_;
  static std::string load_error_;
};
BpeTokenizer* Roberta::tokenizer_ = nullptr;
std::string Roberta::load_error_;

TEST_F(Roberta, LoadsTheWholeVocabulary) {
  EXPECT_EQ(tokenizer_->vocab_size(), 50265u);
  EXPECT_EQ(tokenizer_->merge_count(), 50000u);
  EXPECT_EQ(tokenizer_->bos_id(), 0);
  EXPECT_EQ(tokenizer_->pad_id(), 1);
  EXPECT_EQ(tokenizer_->eos_id(), 2);
  EXPECT_EQ(tokenizer_->unk_id(), 3);
  std::printf("tokenizer scratch: %zu bytes\n", tokenizer_->scratch_bytes());
}

TEST_F(Roberta, KnownIds) {
  EXPECT_EQ(encode("Hello"), (Ids{0, 31414, 2}));
  EXPECT_EQ(encode(" Hello"), (Ids{0, 20920, 2}));
  EXPECT_EQ(encode(" world"), (Ids{0, 232, 2}));
  EXPECT_EQ(encode("Hello world"), (Ids{0, 31414, 232, 2}));
  EXPECT_EQ(encode("find the chair that is closest to the table"),
            (Ids{0, 26559, 5, 3428, 14, 16, 8099, 7, 5, 2103, 2}));
}

TEST_F(Roberta, OverLongPromptsKeep256Ids) {
  std::string text;
  for (int i = 0; i < 40; ++i) text += "find the red chair that is closest to the wooden table. ";
  bool truncated = false;
  const Ids ids = encode(text, &truncated);
  EXPECT_TRUE(truncated);
  ASSERT_EQ(ids.size(), 256u);
  EXPECT_EQ(ids.front(), 0);
  EXPECT_EQ(ids.back(), 2);
  EXPECT_EQ(ids[1], 26559);  // "find"
}

TEST_F(Roberta, ManyPromptsAfterStartUpAllocateNothing) {
  if (!alloc::hooks_installed()) GTEST_SKIP() << "allocation hooks not linked (sanitizer build)";
  alloc::register_project_thread();
  std::vector<std::string> prompts = {"Hello", "find the chair that is closest to the table",
                                      "the lamp on top of the nightstand, left of the bed",
                                      "caf\xC3\xA9 \xE6\xA4\x85\xE5\xAD\x90 \xF0\x9F\xAA\x91 it's 42!",
                                      std::string(20000, 'a'), std::string(3000, ' ') + "x", "bad \xC3"};
  std::string long_text;
  for (int i = 0; i < 30; ++i) long_text += "select the wooden chair between the sofa and the door ";
  prompts.push_back(long_text);
  TokenIds out;
  size_t total = 0;
  const alloc::Counts before = alloc::snapshot();
  for (int round = 0; round < 50; ++round) {
    for (const std::string& p : prompts) {
      (void)tokenizer_->encode(p, &out);
      total += out.count;
    }
  }
  const alloc::Counts spent = alloc::difference(alloc::snapshot(), before);
  EXPECT_EQ(spent.project(), 0u) << "project allocations while encoding";
  EXPECT_GT(total, 0u);
}

}  // namespace
}  // namespace ep::text
