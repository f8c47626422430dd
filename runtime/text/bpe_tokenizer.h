// RoBERTa's byte-level BPE tokenizer (the GPT-2 scheme): UTF-8 validation, GPT-2
// pre-tokenisation, bytes spelled in the byte-to-unicode alphabet, merges applied by rank, and
// <s> ... </s> around the pieces.
//
// Start-up: from_directory() or from_bytes() parse vocab.json and merges.txt into fixed tables
// and allocate every scratch buffer. Frame loop: encode() allocates nothing.
//
// Length: the official pipeline sets no maximum and fails past 256 ids. Here an encoding holds
// at most 256 ids including <s> and </s>: the first 254 pieces are kept and `truncated` says
// that more followed. A pre-token longer than Options::max_word_bytes (a whitespace or letter
// run of 16 KiB by default) is encoded in chunks of that many bytes, cut at code point
// boundaries; below that the pieces are exactly the unbounded algorithm's.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "embodied/core/status.h"

namespace ep::text {

struct TokenIds {
  static constexpr size_t kCapacity = 256;  // ids, <s> and </s> included
  std::array<int32_t, kCapacity> ids{};
  uint32_t count = 0;
  bool truncated = false;  // pieces after the first kCapacity - 2 were dropped
  std::span<const int32_t> view() const { return {ids.data(), count}; }
};

class BpeTokenizer {
 public:
  struct Options {
    size_t max_word_bytes = 16384;  // longest pre-token encoded in one piece; sizes the scratch
  };

  // Reads DIR/vocab.json and DIR/merges.txt.
  static Expected<BpeTokenizer> from_directory(const std::string& dir, const Options& options);
  static Expected<BpeTokenizer> from_directory(const std::string& dir) { return from_directory(dir, Options{}); }
  // The two files' bytes, e.g. as carried in a model file.
  static Expected<BpeTokenizer> from_bytes(std::span<const uint8_t> vocab_json,
                                           std::span<const uint8_t> merges_txt, const Options& options);
  static Expected<BpeTokenizer> from_bytes(std::span<const uint8_t> vocab_json,
                                           std::span<const uint8_t> merges_txt) {
    return from_bytes(vocab_json, merges_txt, Options{});
  }

  // Encodes one prompt into `out`. Invalid UTF-8 is kInvalidArgument (naming the byte offset)
  // and leaves out->count == 0. Not thread-safe: the scratch belongs to this object.
  Status encode(std::string_view utf8, TokenIds* out);

  int32_t bos_id() const { return bos_id_; }  // <s>
  int32_t eos_id() const { return eos_id_; }  // </s>
  int32_t unk_id() const { return unk_id_; }  // <unk>: a merge result absent from the vocabulary
  int32_t pad_id() const { return pad_id_; }  // <pad>, -1 when the vocabulary has none
  size_t vocab_size() const { return vocab_size_; }
  size_t merge_count() const { return merge_count_; }  // merges that can apply
  size_t scratch_bytes() const;

  BpeTokenizer(BpeTokenizer&&) noexcept = default;
  BpeTokenizer& operator=(BpeTokenizer&&) noexcept = default;
  BpeTokenizer(const BpeTokenizer&) = delete;
  BpeTokenizer& operator=(const BpeTokenizer&) = delete;

 private:
  BpeTokenizer() = default;
  class Builder;

  struct PairSlot {
    uint32_t left = kEmpty;
    uint32_t right = 0;
    uint32_t rank = 0;
    uint32_t result = 0;
  };
  struct Candidate {  // a mergeable adjacent pair in the word being encoded
    uint32_t rank;
    uint32_t left_pos, right_pos;
    uint32_t left_sym, right_sym;
  };
  static constexpr uint32_t kEmpty = 0xFFFFFFFFu;

  const PairSlot* find_pair(uint32_t left, uint32_t right) const;
  // Runs BPE over one chunk of bytes and appends the pieces; false once the output is full.
  bool encode_chunk(std::string_view chunk, TokenIds* out);
  bool emit(int32_t id, TokenIds* out);
  void push_candidate(const Candidate& c);
  Candidate pop_candidate();
  void consider_pair(uint32_t left_pos, uint32_t right_pos, std::vector<Candidate>* into, size_t* count);

  std::vector<PairSlot> pairs_;           // open addressing, power-of-two size
  std::vector<int32_t> symbol_vocab_id_;  // symbol -> vocabulary id (unk when absent)
  int32_t bos_id_ = -1, eos_id_ = -1, unk_id_ = -1, pad_id_ = -1;
  size_t vocab_size_ = 0;
  size_t merge_count_ = 0;
  size_t max_word_bytes_ = 0;

  // Scratch, sized at start-up for max_word_bytes.
  std::vector<uint32_t> sym_, prev_, next_;
  std::vector<Candidate> heap_, pending_;
  size_t heap_size_ = 0;
};

}  // namespace ep::text
