// A small vocabulary in the RoBERTa layout for tokenizer tests that need no data files:
// <s>=0 <pad>=1 </s>=2 <unk>=3, the 256 byte symbols at 4 + byte, then the given extra tokens.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "embodied/text/byte_unicode.h"
#include "embodied/core/utf8.h"

namespace ep::text::test {

// A byte string spelled in the byte-to-unicode alphabet.
inline std::string spell(const std::string& bytes) {
  std::string out;
  char buf[4];
  for (unsigned char b : bytes) out.append(buf, encode_utf8(byte_to_unicode(b), buf));
  return out;
}

inline std::string json_quote(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out.push_back('\\');
    out.push_back(c);
  }
  return out + "\"";
}

inline constexpr int32_t byte_id(unsigned char b) { return 4 + b; }

struct TinyVocab {
  std::string vocab_json;
  std::string merges_txt;
  std::span<const uint8_t> vocab() const { return {reinterpret_cast<const uint8_t*>(vocab_json.data()), vocab_json.size()}; }
  std::span<const uint8_t> merges() const { return {reinterpret_cast<const uint8_t*>(merges_txt.data()), merges_txt.size()}; }
};

// `tokens` (raw bytes) get ids 260, 261, ...; `merges` are raw-byte pairs in rank order.
inline TinyVocab make_tiny_vocab(const std::vector<std::string>& tokens,
                                 const std::vector<std::pair<std::string, std::string>>& merges) {
  TinyVocab v;
  v.vocab_json = "{\"<s>\": 0, \"<pad>\": 1, \"</s>\": 2, \"<unk>\": 3";
  for (int b = 0; b < 256; ++b) {
    v.vocab_json += ", " + json_quote(spell(std::string(1, static_cast<char>(b)))) + ": " + std::to_string(byte_id(b));
  }
  for (size_t i = 0; i < tokens.size(); ++i) {
    v.vocab_json += ", " + json_quote(spell(tokens[i])) + ": " + std::to_string(260 + i);
  }
  v.vocab_json += "}";
  v.merges_txt = "#version: 0.2\n";
  for (const auto& [l, r] : merges) v.merges_txt += spell(l) + " " + spell(r) + "\n";
  return v;
}

}  // namespace ep::text::test
