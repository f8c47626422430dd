// Fuzzes the start-up parsers with arbitrary vocab.json and merges.txt bytes (as a model file
// could carry them): the input is split at its first 0xFF byte (or in the middle); loading must
// give a Status, and a vocabulary that loads must encode a few prompts within its bounds.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <span>

#include "embodied/text/bpe_tokenizer.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  size_t cut = size / 2;
  for (size_t i = 0; i < size; ++i) {
    if (data[i] == 0xFF) {
      cut = i;
      break;
    }
  }
  const std::span<const uint8_t> vocab(data, cut);
  const std::span<const uint8_t> merges(data + (cut < size ? cut + 1 : size), size - (cut < size ? cut + 1 : size));
  ep::text::BpeTokenizer::Options options;
  options.max_word_bytes = 32;
  auto tok = ep::text::BpeTokenizer::from_bytes(vocab, merges, options);
  if (!tok) return 0;
  ep::text::TokenIds ids;
  for (const char* prompt : {"", "find the chair", "aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa bb", "it's 42 \xC3\xA9"}) {
    if (!tok->encode(prompt, &ids).is_ok()) std::abort();
    for (uint32_t i = 0; i < ids.count; ++i) {
      if (ids.ids[i] < 0 || static_cast<size_t>(ids.ids[i]) >= tok->vocab_size()) std::abort();
    }
  }
  return 0;
}
