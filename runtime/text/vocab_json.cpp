#include "embodied/text/vocab_json.h"

#include <new>
#include <string>
#include <string_view>
#include <unordered_set>

#include "embodied/core/utf8.h"

namespace ep::text {
namespace {

class Parser {
 public:
  explicit Parser(std::string_view s) : s_(s) {}

  Status parse(std::vector<VocabEntry>* out) {
    skip_space();
    if (!consume('{')) return error("expected '{' to open the object");
    skip_space();
    std::unordered_set<std::string> seen;
    if (consume('}')) return finish();
    for (;;) {
      skip_space();
      const size_t key_at = i_;
      VocabEntry e;
      EP_RETURN_IF_ERROR(parse_string(&e.key));
      skip_space();
      if (!consume(':')) return error("expected ':' after a key");
      skip_space();
      EP_RETURN_IF_ERROR(parse_id(&e.id));
      if (!seen.insert(e.key).second) {
        return Status::error(StatusCode::kCorruptData, "vocab.json: duplicate key at byte %zu", key_at);
      }
      out->push_back(std::move(e));
      skip_space();
      if (consume(',')) continue;
      if (consume('}')) return finish();
      return error("expected ',' or '}' after a value");
    }
  }

 private:
  Status finish() {
    skip_space();
    if (i_ != s_.size()) return error("unexpected bytes after the object");
    return Status::ok();
  }
  Status error(const char* what) const {
    return Status::error(StatusCode::kCorruptData, "vocab.json: %s at byte %zu", what, i_);
  }
  void skip_space() {
    while (i_ < s_.size() && (s_[i_] == ' ' || s_[i_] == '\t' || s_[i_] == '\n' || s_[i_] == '\r')) ++i_;
  }
  bool consume(char c) {
    if (i_ < s_.size() && s_[i_] == c) {
      ++i_;
      return true;
    }
    return false;
  }

  Status parse_hex4(uint32_t* v) {
    if (i_ + 4 > s_.size()) return error("\\u escape cut off");
    uint32_t x = 0;
    for (int k = 0; k < 4; ++k) {
      const char c = s_[i_ + k];
      x <<= 4;
      if (c >= '0' && c <= '9') x |= c - '0';
      else if (c >= 'a' && c <= 'f') x |= c - 'a' + 10;
      else if (c >= 'A' && c <= 'F') x |= c - 'A' + 10;
      else return error("bad hex digit in a \\u escape");
    }
    i_ += 4;
    *v = x;
    return Status::ok();
  }

  Status parse_string(std::string* out) {
    if (!consume('"')) return error("expected '\"' to open a string");
    const size_t raw_start = i_;
    for (;;) {
      if (i_ >= s_.size()) return error("string not closed");
      const auto c = static_cast<unsigned char>(s_[i_]);
      if (c == '"') break;
      if (c < 0x20) return error("control character in a string");
      if (c != '\\') {
        out->push_back(static_cast<char>(c));
        ++i_;
        continue;
      }
      ++i_;
      if (i_ >= s_.size()) return error("escape cut off");
      const char e = s_[i_++];
      switch (e) {
        case '"': out->push_back('"'); break;
        case '\\': out->push_back('\\'); break;
        case '/': out->push_back('/'); break;
        case 'b': out->push_back('\b'); break;
        case 'f': out->push_back('\f'); break;
        case 'n': out->push_back('\n'); break;
        case 'r': out->push_back('\r'); break;
        case 't': out->push_back('\t'); break;
        case 'u': {
          uint32_t cp = 0;
          EP_RETURN_IF_ERROR(parse_hex4(&cp));
          if (cp >= 0xDC00 && cp <= 0xDFFF) return error("lone low surrogate in a \\u escape");
          if (cp >= 0xD800 && cp <= 0xDBFF) {
            if (i_ + 2 > s_.size() || s_[i_] != '\\' || s_[i_ + 1] != 'u') {
              return error("high surrogate not followed by a \\u low surrogate");
            }
            i_ += 2;
            uint32_t low = 0;
            EP_RETURN_IF_ERROR(parse_hex4(&low));
            if (low < 0xDC00 || low > 0xDFFF) return error("high surrogate not followed by a low surrogate");
            cp = 0x10000 + ((cp - 0xD800) << 10) + (low - 0xDC00);
          }
          char buf[4];
          const size_t n = encode_utf8(cp, buf);
          out->append(buf, n);
          break;
        }
        default:
          return error("unknown escape");
      }
    }
    // Raw (unescaped) bytes must be UTF-8; checking the whole decoded key covers them.
    if (Status st = validate_utf8(*out); !st.is_ok()) {
      return Status::error(StatusCode::kCorruptData, "vocab.json: string at byte %zu: %s", raw_start,
                           st.message());
    }
    ++i_;  // closing quote
    return Status::ok();
  }

  Status parse_id(int32_t* id) {
    if (i_ >= s_.size() || s_[i_] < '0' || s_[i_] > '9') return error("expected a non-negative integer id");
    if (s_[i_] == '0' && i_ + 1 < s_.size() && s_[i_ + 1] >= '0' && s_[i_ + 1] <= '9') {
      return error("leading zero in an id");
    }
    int64_t v = 0;
    while (i_ < s_.size() && s_[i_] >= '0' && s_[i_] <= '9') {
      v = v * 10 + (s_[i_] - '0');
      if (v > INT32_MAX) return error("id above 2^31 - 1");
      ++i_;
    }
    if (i_ < s_.size() && (s_[i_] == '.' || s_[i_] == 'e' || s_[i_] == 'E')) return error("id is not an integer");
    *id = static_cast<int32_t>(v);
    return Status::ok();
  }

  std::string_view s_;
  size_t i_ = 0;
};

}  // namespace

Expected<std::vector<VocabEntry>> parse_vocab_json(std::string_view json) {
  try {
    std::vector<VocabEntry> entries;
    Parser p(json);
    EP_RETURN_IF_ERROR(p.parse(&entries));
    return entries;
  } catch (const std::bad_alloc&) {
    return Status(StatusCode::kOutOfMemory, "vocab.json: out of memory while parsing");
  }
}

}  // namespace ep::text
