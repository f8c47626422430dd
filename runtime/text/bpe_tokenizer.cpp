#include "embodied/text/bpe_tokenizer.h"

#include <cstdio>
#include <new>
#include <string>
#include <unordered_map>
#include <utility>

#include "embodied/text/byte_unicode.h"
#include "embodied/text/merges_txt.h"
#include "embodied/text/pretokenizer.h"
#include "embodied/core/utf8.h"
#include "embodied/text/vocab_json.h"

namespace ep::text {
namespace {

constexpr uint32_t kNone = 0xFFFFFFFFu;  // no neighbour / dead symbol

uint64_t pair_hash(uint32_t left, uint32_t right) {
  uint64_t h = (static_cast<uint64_t>(left) << 32) | right;
  h ^= h >> 33;
  h *= 0xff51afd7ed558ccdULL;
  h ^= h >> 33;
  return h;
}

// Spells a string of the byte-to-unicode alphabet as the bytes it stands for; false when a
// code point lies outside the alphabet (such a vocabulary entry can never be produced).
bool alphabet_to_bytes(std::string_view utf8, std::string* bytes) {
  bytes->clear();
  for (size_t i = 0; i < utf8.size();) {
    const CodePoint c = decode_utf8_at(utf8, i);
    const int b = unicode_to_byte(c.value);
    if (b < 0) return false;
    bytes->push_back(static_cast<char>(b));
    i += c.length;
  }
  return true;
}

Expected<std::string> read_file(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return Status::error(StatusCode::kNotFound, "cannot open %s", path.c_str());
  std::string data;
  char buf[65536];
  size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof(buf), f)) > 0) data.append(buf, n);
  const bool failed = std::ferror(f) != 0;
  std::fclose(f);
  if (failed) return Status::error(StatusCode::kIoError, "read error in %s", path.c_str());
  return data;
}

std::string_view as_chars(std::span<const uint8_t> bytes) {
  return {reinterpret_cast<const char*>(bytes.data()), bytes.size()};
}

}  // namespace

class BpeTokenizer::Builder {
 public:
  static Expected<BpeTokenizer> build(std::string_view vocab_json, std::string_view merges_txt,
                                      const Options& options) {
    if (options.max_word_bytes < 4 || options.max_word_bytes > (1u << 26)) {
      return Status::error(StatusCode::kInvalidArgument,
                           "tokenizer: max_word_bytes %zu outside [4, 2^26]", options.max_word_bytes);
    }
    EP_ASSIGN_OR_RETURN(std::vector<VocabEntry> vocab, parse_vocab_json(vocab_json));
    EP_ASSIGN_OR_RETURN(std::vector<MergeRule> merges, parse_merges_txt(merges_txt));

    BpeTokenizer t;
    t.vocab_size_ = vocab.size();
    t.max_word_bytes_ = options.max_word_bytes;

    // Ids must be 0..N-1, each once: the encoder's embedding table has N rows.
    std::vector<const char*> key_of_id(vocab.size(), nullptr);
    std::unordered_map<std::string, int32_t> id_of_bytes;
    std::string bytes;
    for (const VocabEntry& e : vocab) {
      if (static_cast<size_t>(e.id) >= vocab.size()) {
        return Status::error(StatusCode::kCorruptData, "vocab.json: id %d of \"%.40s\" is not below the entry count %zu",
                             e.id, e.key.c_str(), vocab.size());
      }
      if (key_of_id[e.id]) {
        return Status::error(StatusCode::kCorruptData, "vocab.json: id %d is used by \"%.40s\" and \"%.40s\"", e.id,
                             key_of_id[e.id], e.key.c_str());
      }
      key_of_id[e.id] = e.key.c_str();
      if (e.key == "<s>") t.bos_id_ = e.id;
      if (e.key == "</s>") t.eos_id_ = e.id;
      if (e.key == "<unk>") t.unk_id_ = e.id;
      if (e.key == "<pad>") t.pad_id_ = e.id;
      if (alphabet_to_bytes(e.key, &bytes)) id_of_bytes.emplace(bytes, e.id);
    }
    if (t.bos_id_ < 0 || t.eos_id_ < 0 || t.unk_id_ < 0) {
      return Status(StatusCode::kCorruptData, "vocab.json: <s>, </s> or <unk> is missing");
    }

    // Symbols: the 256 single bytes, then every merge result. A merge's parts may be results of
    // later merges, so all results are named before the pairs are resolved.
    std::unordered_map<std::string, uint32_t> symbol_of;
    std::vector<std::string> symbol_bytes;
    for (int b = 0; b < 256; ++b) {
      symbol_bytes.emplace_back(1, static_cast<char>(b));
      symbol_of.emplace(symbol_bytes.back(), b);
    }
    std::vector<std::pair<std::string, std::string>> merge_bytes;
    merge_bytes.reserve(merges.size());
    for (const MergeRule& m : merges) {
      std::string l, r;
      if (!alphabet_to_bytes(m.left, &l) || !alphabet_to_bytes(m.right, &r)) {
        return Status::error(StatusCode::kCorruptData,
                             "merges.txt: line %zu has a character outside the byte alphabet", m.line);
      }
      std::string joined = l + r;
      if (symbol_of.emplace(joined, static_cast<uint32_t>(symbol_bytes.size())).second) {
        symbol_bytes.push_back(std::move(joined));
      }
      merge_bytes.emplace_back(std::move(l), std::move(r));
    }

    size_t slots = 16;
    while (slots < 2 * merges.size()) slots *= 2;
    t.pairs_.assign(slots, PairSlot{});
    for (size_t rank = 0; rank < merges.size(); ++rank) {
      const auto li = symbol_of.find(merge_bytes[rank].first);
      const auto ri = symbol_of.find(merge_bytes[rank].second);
      if (li == symbol_of.end() || ri == symbol_of.end()) continue;  // a part never appears: cannot fire
      const uint32_t result = symbol_of.at(merge_bytes[rank].first + merge_bytes[rank].second);
      const uint32_t left = li->second, right = ri->second;
      size_t s = pair_hash(left, right) & (slots - 1);
      while (t.pairs_[s].left != kEmpty) {
        if (t.pairs_[s].left == left && t.pairs_[s].right == right) {
          return Status::error(StatusCode::kCorruptData, "merges.txt: line %zu repeats line %zu",
                               merges[rank].line, merges[t.pairs_[s].rank].line);
        }
        s = (s + 1) & (slots - 1);
      }
      t.pairs_[s] = {left, right, static_cast<uint32_t>(rank), result};
      ++t.merge_count_;
    }

    t.symbol_vocab_id_.resize(symbol_bytes.size());
    for (size_t s = 0; s < symbol_bytes.size(); ++s) {
      const auto it = id_of_bytes.find(symbol_bytes[s]);
      t.symbol_vocab_id_[s] = it == id_of_bytes.end() ? t.unk_id_ : it->second;
    }

    const size_t n = options.max_word_bytes;
    t.sym_.assign(n, 0);
    t.prev_.assign(n, 0);
    t.next_.assign(n, 0);
    // Each merge adds at most two candidates to the n - 1 initial ones.
    t.heap_.assign(3 * n, Candidate{});
    t.pending_.assign(2 * n, Candidate{});
    return t;
  }
};

Expected<BpeTokenizer> BpeTokenizer::from_bytes(std::span<const uint8_t> vocab_json,
                                                std::span<const uint8_t> merges_txt, const Options& options) {
  try {
    return Builder::build(as_chars(vocab_json), as_chars(merges_txt), options);
  } catch (const std::bad_alloc&) {
    return Status(StatusCode::kOutOfMemory, "tokenizer: out of memory while loading the vocabulary");
  }
}

Expected<BpeTokenizer> BpeTokenizer::from_directory(const std::string& dir, const Options& options) {
  try {
    EP_ASSIGN_OR_RETURN(std::string vocab, read_file(dir + "/vocab.json"));
    EP_ASSIGN_OR_RETURN(std::string merges, read_file(dir + "/merges.txt"));
    auto t = Builder::build(vocab, merges, options);
    if (!t) return t.status().with_context("tokenizer in %s", dir.c_str());
    return t;
  } catch (const std::bad_alloc&) {
    return Status(StatusCode::kOutOfMemory, "tokenizer: out of memory while loading the vocabulary");
  }
}

size_t BpeTokenizer::scratch_bytes() const {
  return (sym_.size() + prev_.size() + next_.size()) * sizeof(uint32_t) +
         (heap_.size() + pending_.size()) * sizeof(Candidate);
}

const BpeTokenizer::PairSlot* BpeTokenizer::find_pair(uint32_t left, uint32_t right) const {
  const size_t mask = pairs_.size() - 1;
  for (size_t s = pair_hash(left, right) & mask;; s = (s + 1) & mask) {
    const PairSlot& p = pairs_[s];
    if (p.left == kEmpty) return nullptr;
    if (p.left == left && p.right == right) return &p;
  }
}

namespace {
bool before(const auto& a, const auto& b) {
  return a.rank != b.rank ? a.rank < b.rank : a.left_pos < b.left_pos;
}
}  // namespace

void BpeTokenizer::push_candidate(const Candidate& c) {
  size_t i = heap_size_++;
  heap_[i] = c;
  while (i > 0) {
    const size_t parent = (i - 1) / 2;
    if (!before(heap_[i], heap_[parent])) break;
    std::swap(heap_[i], heap_[parent]);
    i = parent;
  }
}

BpeTokenizer::Candidate BpeTokenizer::pop_candidate() {
  const Candidate top = heap_[0];
  heap_[0] = heap_[--heap_size_];
  size_t i = 0;
  for (;;) {
    const size_t l = 2 * i + 1, r = l + 1;
    size_t best = i;
    if (l < heap_size_ && before(heap_[l], heap_[best])) best = l;
    if (r < heap_size_ && before(heap_[r], heap_[best])) best = r;
    if (best == i) break;
    std::swap(heap_[i], heap_[best]);
    i = best;
  }
  return top;
}

void BpeTokenizer::consider_pair(uint32_t left_pos, uint32_t right_pos, std::vector<Candidate>* into,
                                 size_t* count) {
  if (const PairSlot* p = find_pair(sym_[left_pos], sym_[right_pos])) {
    (*into)[(*count)++] = {p->rank, left_pos, right_pos, sym_[left_pos], sym_[right_pos]};
  }
}

bool BpeTokenizer::emit(int32_t id, TokenIds* out) {
  if (out->count >= TokenIds::kCapacity - 1) {  // room is kept for </s>
    out->truncated = true;
    return false;
  }
  out->ids[out->count++] = id;
  return true;
}

bool BpeTokenizer::encode_chunk(std::string_view chunk, TokenIds* out) {
  const auto n = static_cast<uint32_t>(chunk.size());
  for (uint32_t i = 0; i < n; ++i) {
    sym_[i] = static_cast<uint8_t>(chunk[i]);
    prev_[i] = i == 0 ? kNone : i - 1;
    next_[i] = i + 1 == n ? kNone : i + 1;
  }
  heap_size_ = 0;
  size_t initial = 0;
  for (uint32_t i = 0; i + 1 < n; ++i) consider_pair(i, i + 1, &heap_, &initial);
  // The initial candidates are pushed one by one to keep the heap order.
  for (size_t k = 0; k < initial; ++k) push_candidate(heap_[heap_size_]);

  // GPT-2's rule: take the lowest-ranked pair present, merge all its occurrences left to right,
  // repeat. Candidates of one rank pop in position order; pairs created while merging a rank
  // wait in pending_ until that rank is done, so a lower-ranked new pair cannot cut in.
  auto valid = [&](const Candidate& c) {
    return sym_[c.left_pos] == c.left_sym && sym_[c.right_pos] == c.right_sym && next_[c.left_pos] == c.right_pos;
  };
  while (heap_size_ > 0) {
    Candidate c = pop_candidate();
    if (!valid(c)) continue;
    const uint32_t rank = c.rank;
    size_t pending = 0;
    for (;;) {
      if (valid(c)) {
        const uint32_t l = c.left_pos, r = c.right_pos;
        sym_[l] = find_pair(c.left_sym, c.right_sym)->result;
        sym_[r] = kNone;
        next_[l] = next_[r];
        if (next_[r] != kNone) prev_[next_[r]] = l;
        if (prev_[l] != kNone) consider_pair(prev_[l], l, &pending_, &pending);
        if (next_[l] != kNone) consider_pair(l, next_[l], &pending_, &pending);
      }
      if (heap_size_ == 0 || heap_[0].rank != rank) break;
      c = pop_candidate();
    }
    for (size_t k = 0; k < pending; ++k) push_candidate(pending_[k]);
  }

  for (uint32_t i = 0; i != kNone; i = next_[i]) {
    if (!emit(symbol_vocab_id_[sym_[i]], out)) return false;
  }
  return true;
}

Status BpeTokenizer::encode(std::string_view utf8, TokenIds* out) {
  out->count = 0;
  out->truncated = false;
  EP_RETURN_IF_ERROR(validate_utf8(utf8));
  out->ids[out->count++] = bos_id_;
  bool room = true;
  for (size_t pos = 0; room && pos < utf8.size();) {
    std::string_view word = utf8.substr(pos, gpt2_pretoken_length(utf8, pos));
    pos += word.size();
    while (room && !word.empty()) {
      size_t take = word.size();
      if (take > max_word_bytes_) {
        take = max_word_bytes_;
        while ((static_cast<uint8_t>(word[take]) & 0xC0) == 0x80) --take;  // code point boundary
      }
      room = encode_chunk(word.substr(0, take), out);
      word.remove_prefix(take);
    }
  }
  // truncated is only set when a piece found no room, so a prompt of exactly 254 pieces is not.
  out->ids[out->count++] = eos_id_;
  return Status::ok();
}

}  // namespace ep::text
