#include "embodied/text/vocab_json.h"

#include <cstdint>
#include <iterator>
#include <new>
#include <string>
#include <string_view>
#include <unordered_set>

#include <nlohmann/json.hpp>

#include "embodied/core/utf8.h"

namespace ep::text {
namespace {

// A byte iterator that publishes how far the parser has read: SAX events carry no position,
// and a key's or value's offset is found from there.
class CountingIterator {
 public:
  using iterator_category = std::input_iterator_tag;
  using value_type = char;
  using difference_type = std::ptrdiff_t;
  using pointer = const char*;
  using reference = const char&;

  CountingIterator(const char* p, const char** read_to) : p_(p), read_to_(read_to) {}
  reference operator*() const { return *p_; }
  CountingIterator& operator++() {
    *read_to_ = ++p_;
    return *this;
  }
  CountingIterator operator++(int) {
    CountingIterator before = *this;
    ++*this;
    return before;
  }
  bool operator==(const CountingIterator& o) const { return p_ == o.p_; }
  bool operator!=(const CountingIterator& o) const { return p_ != o.p_; }

 private:
  const char* p_;
  const char** read_to_;
};

// One object of string keys and non-negative integer values; anything else stops the parse
// (returning false from an event) with the reason kept. Nothing deeper than the one object is
// ever opened, so hostile nesting costs nothing.
class VocabHandler : public nlohmann::json_sax<nlohmann::json> {
 public:
  VocabHandler(std::string_view json, std::vector<VocabEntry>* out) : s_(json), read_to_(json.data()), out_(out) {}

  CountingIterator begin() { return {s_.data(), &read_to_}; }
  CountingIterator end() { return {s_.data() + s_.size(), &read_to_}; }
  Status status() const { return status_; }

  bool start_object(std::size_t) override {
    if (state_ == State::kBeforeObject) {
      state_ = State::kInObject;
      return true;
    }
    return refuse_value();
  }
  bool key(string_t& k) override {
    // The lexer has just read the closing quote: the key starts at the matching opening one.
    const size_t closing = offset() - 1;
    key_at_ = opening_quote(closing);
    value_at_ = skip_separator(closing + 1);
    if (Status st = validate_utf8(k); !st.is_ok()) {
      return fail(Status::error(StatusCode::kCorruptData, "vocab.json: string at byte %zu: %s", key_at_ + 1,
                                st.message()));
    }
    entry_.key = std::move(k);
    return true;
  }
  bool number_unsigned(number_unsigned_t v) override {
    if (state_ != State::kInObject) return refuse_value();
    if (v > static_cast<number_unsigned_t>(INT32_MAX)) return fail_at(value_at_, "id above 2^31 - 1");
    if (!seen_.insert(entry_.key).second) return fail_at(key_at_, "duplicate key");
    entry_.id = static_cast<int32_t>(v);
    out_->push_back(std::move(entry_));
    entry_ = VocabEntry{};
    return true;
  }
  bool number_float(number_float_t, const string_t& text) override {
    if (state_ != State::kInObject) return refuse_value();
    // Digits alone reach here only when they overflow 64 bits.
    const bool digits = text.find_first_not_of("0123456789") == std::string::npos;
    return fail_at(value_at_, digits ? "id above 2^31 - 1" : "id is not an integer");
  }
  bool end_object() override {
    state_ = State::kAfterObject;
    return true;
  }
  bool null() override { return refuse_value(); }
  bool boolean(bool) override { return refuse_value(); }
  bool number_integer(number_integer_t) override { return refuse_value(); }  // negative
  bool string(string_t&) override { return refuse_value(); }
  bool binary(binary_t&) override { return refuse_value(); }
  bool start_array(std::size_t) override { return refuse_value(); }
  bool end_array() override { return refuse_value(); }

  bool parse_error(std::size_t position, const std::string& last_token,
                   const nlohmann::json::exception& e) override {
    // `position` counts the bytes read (the end of input once): the last one is where it failed.
    const size_t at = position > 0 ? position - 1 : 0;
    if (state_ == State::kBeforeObject) return fail_at(first_byte(), "expected '{' to open the object");
    if (state_ == State::kAfterObject) return fail_at(at, "unexpected bytes after the object");
    return fail(Status::error(StatusCode::kCorruptData, "vocab.json: %s at byte %zu",
                              describe(e.what(), last_token).c_str(), at));
  }

 private:
  enum class State : uint8_t { kBeforeObject, kInObject, kAfterObject };

  size_t offset() const { return static_cast<size_t>(read_to_ - s_.data()); }
  static bool is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }
  size_t skip_space(size_t i) const {
    while (i < s_.size() && is_space(s_[i])) ++i;
    return i;
  }
  size_t first_byte() const { return skip_space(0); }
  // After a key: the value's first byte, past the ':' and any space.
  size_t skip_separator(size_t i) const {
    i = skip_space(i);
    if (i < s_.size() && s_[i] == ':') ++i;
    return skip_space(i);
  }
  // The opening quote of the string whose closing quote is at `closing`: the nearest quote
  // before it that no backslash escapes (inside a valid string every quote is escaped).
  size_t opening_quote(size_t closing) const {
    for (size_t i = closing; i-- > 0;) {
      if (s_[i] != '"') continue;
      size_t backslashes = 0;
      while (backslashes < i && s_[i - 1 - backslashes] == '\\') ++backslashes;
      if (backslashes % 2 == 0) return i;
    }
    return 0;
  }
  // nlohmann's reason without its "[json.exception...] parse error at line L, column C: "
  // prefix and without the text of the token it last read (input bytes, of any length).
  static std::string describe(std::string what, const std::string& last_token) {
    if (const size_t c = what.find("column "); c != std::string::npos) {
      if (const size_t k = what.find(": ", c); k != std::string::npos) what.erase(0, k + 2);
    }
    const std::string read = "; last read: '" + last_token + "'";
    if (const size_t r = what.find(read); r != std::string::npos) what.erase(r, read.size());
    return what;
  }

  bool refuse_value() {
    if (state_ == State::kBeforeObject) return fail_at(first_byte(), "expected '{' to open the object");
    return fail_at(value_at_, "expected a non-negative integer id");
  }
  bool fail_at(size_t at, const char* what) {
    return fail(Status::error(StatusCode::kCorruptData, "vocab.json: %s at byte %zu", what, at));
  }
  bool fail(Status st) {
    if (status_.is_ok()) status_ = std::move(st);
    return false;
  }

  std::string_view s_;
  const char* read_to_;
  std::vector<VocabEntry>* out_;
  State state_ = State::kBeforeObject;
  size_t key_at_ = 0, value_at_ = 0;
  VocabEntry entry_;
  std::unordered_set<std::string> seen_;
  Status status_;
};

}  // namespace

Expected<std::vector<VocabEntry>> parse_vocab_json(std::string_view json) {
  // nlohmann reports through the handler (no exception on bad input); only memory can throw,
  // and nothing escapes this boundary.
  try {
    std::vector<VocabEntry> entries;
    VocabHandler handler(json, &entries);
    const bool ok = nlohmann::json::sax_parse(handler.begin(), handler.end(), &handler);
    if (!handler.status().is_ok()) return handler.status();
    if (!ok) return Status(StatusCode::kCorruptData, "vocab.json: not parsed");
    return entries;
  } catch (const std::bad_alloc&) {
    return Status(StatusCode::kOutOfMemory, "vocab.json: out of memory while parsing");
  } catch (const std::exception& e) {
    return Status::error(StatusCode::kCorruptData, "vocab.json: %s", e.what());
  }
}

}  // namespace ep::text
