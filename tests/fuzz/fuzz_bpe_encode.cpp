// Fuzzes BpeTokenizer::encode with arbitrary prompt bytes: valid UTF-8 must give <s> ... </s>
// with ids in the vocabulary and at most 256 of them, invalid UTF-8 an error, and the same
// bytes the same ids twice. Uses the roberta-base files when present (EP_SOURCE_DIR or the
// repository's ../shared/data), otherwise a small vocabulary with a few merges.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <string_view>

#include "embodied/text/bpe_tokenizer.h"
#include "embodied/core/utf8.h"
#include "tiny_vocab.h"

namespace {

std::unique_ptr<ep::text::BpeTokenizer> load() {
  const char* src = std::getenv("EP_SOURCE_DIR");
  ep::text::BpeTokenizer::Options short_words;
  short_words.max_word_bytes = 256;  // reach the chunking path with short inputs
  auto real = ep::text::BpeTokenizer::from_directory(
      std::string(src ? src : EP_REPOSITORY_ROOT) + "/../shared/data/roberta-base", short_words);
  if (real) return std::make_unique<ep::text::BpeTokenizer>(std::move(real).value());
  std::fprintf(stderr, "fuzz_bpe_encode: %s; using a small vocabulary\n", real.status().message());
  const auto tiny = ep::text::test::make_tiny_vocab(
      {"ab", "abc", "aa", " a", "\xC3\xA9"}, {{"a", "b"}, {"ab", "c"}, {"a", "a"}, {" ", "a"}, {"\xC3", "\xA9"}});
  short_words.max_word_bytes = 64;
  auto t = ep::text::BpeTokenizer::from_bytes(tiny.vocab(), tiny.merges(), short_words);
  if (!t) std::abort();
  return std::make_unique<ep::text::BpeTokenizer>(std::move(t).value());
}

void check(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "invariant broken: %s\n", what);
    std::abort();
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static std::unique_ptr<ep::text::BpeTokenizer> tok = load();
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  static ep::text::TokenIds a, b;
  const ep::Status st = tok->encode(text, &a);
  check(st.is_ok() == ep::validate_utf8(text).is_ok(), "status agrees with UTF-8 validity");
  if (!st.is_ok()) {
    check(a.count == 0, "an error leaves no ids");
    return 0;
  }
  check(a.count >= 2 && a.count <= ep::text::TokenIds::kCapacity, "id count within [2, 256]");
  check(a.ids[0] == tok->bos_id() && a.ids[a.count - 1] == tok->eos_id(), "<s> first, </s> last");
  check(!a.truncated || a.count == ep::text::TokenIds::kCapacity, "truncated only when full");
  check(size > 0 || a.count == 2, "empty text gives <s></s>");
  for (uint32_t i = 0; i < a.count; ++i) {
    check(a.ids[i] >= 0 && static_cast<size_t>(a.ids[i]) < tok->vocab_size(), "ids inside the vocabulary");
  }
  check(tok->encode(text, &b).is_ok() && a.count == b.count && a.truncated == b.truncated &&
            std::memcmp(a.ids.data(), b.ids.data(), a.count * sizeof(int32_t)) == 0,
        "deterministic");
  return 0;
}
