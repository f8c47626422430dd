#include "embodied/core/utf8.h"

namespace ep {
namespace {

bool is_continuation(uint8_t b) { return (b & 0xC0) == 0x80; }

}  // namespace

Status validate_utf8(std::string_view bytes) {
  const auto* s = reinterpret_cast<const uint8_t*>(bytes.data());
  const size_t n = bytes.size();
  size_t i = 0;
  while (i < n) {
    const uint8_t b = s[i];
    if (b < 0x80) {
      ++i;
      continue;
    }
    size_t len = 0;
    char32_t cp = 0;
    char32_t min = 0;
    if (b >= 0xC2 && b <= 0xDF) {
      len = 2, cp = b & 0x1F, min = 0x80;
    } else if ((b & 0xF0) == 0xE0) {
      len = 3, cp = b & 0x0F, min = 0x800;
    } else if (b >= 0xF0 && b <= 0xF4) {
      len = 4, cp = b & 0x07, min = 0x10000;
    } else {
      return Status::error(StatusCode::kInvalidArgument,
                           "invalid UTF-8 at byte %zu: 0x%02X cannot start a character", i, b);
    }
    if (i + len > n) {
      return Status::error(StatusCode::kInvalidArgument,
                           "invalid UTF-8 at byte %zu: sequence of %zu bytes cut off by the end", i, len);
    }
    for (size_t k = 1; k < len; ++k) {
      if (!is_continuation(s[i + k])) {
        return Status::error(StatusCode::kInvalidArgument,
                             "invalid UTF-8 at byte %zu: 0x%02X is not a continuation byte", i + k,
                             s[i + k]);
      }
      cp = (cp << 6) | (s[i + k] & 0x3F);
    }
    if (cp < min) {
      return Status::error(StatusCode::kInvalidArgument, "invalid UTF-8 at byte %zu: overlong form", i);
    }
    if (cp >= 0xD800 && cp <= 0xDFFF) {
      return Status::error(StatusCode::kInvalidArgument,
                           "invalid UTF-8 at byte %zu: surrogate U+%04X", i, static_cast<unsigned>(cp));
    }
    if (cp > 0x10FFFF) {
      return Status::error(StatusCode::kInvalidArgument,
                           "invalid UTF-8 at byte %zu: U+%X is above U+10FFFF", i, static_cast<unsigned>(cp));
    }
    i += len;
  }
  return Status::ok();
}

CodePoint decode_utf8_at(std::string_view text, size_t pos) {
  const auto* s = reinterpret_cast<const uint8_t*>(text.data()) + pos;
  const uint8_t b = s[0];
  if (b < 0x80) return {b, 1};
  if (b < 0xE0) return {static_cast<char32_t>(((b & 0x1F) << 6) | (s[1] & 0x3F)), 2};
  if (b < 0xF0) {
    return {static_cast<char32_t>(((b & 0x0F) << 12) | ((s[1] & 0x3F) << 6) | (s[2] & 0x3F)), 3};
  }
  return {static_cast<char32_t>(((b & 0x07) << 18) | ((s[1] & 0x3F) << 12) | ((s[2] & 0x3F) << 6) |
                                (s[3] & 0x3F)),
          4};
}

size_t encode_utf8(char32_t cp, char out[4]) {
  if (cp < 0x80) {
    out[0] = static_cast<char>(cp);
    return 1;
  }
  if (cp < 0x800) {
    out[0] = static_cast<char>(0xC0 | (cp >> 6));
    out[1] = static_cast<char>(0x80 | (cp & 0x3F));
    return 2;
  }
  if (cp >= 0xD800 && cp <= 0xDFFF) return 0;
  if (cp < 0x10000) {
    out[0] = static_cast<char>(0xE0 | (cp >> 12));
    out[1] = static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
    out[2] = static_cast<char>(0x80 | (cp & 0x3F));
    return 3;
  }
  if (cp > 0x10FFFF) return 0;
  out[0] = static_cast<char>(0xF0 | (cp >> 18));
  out[1] = static_cast<char>(0x80 | ((cp >> 12) & 0x3F));
  out[2] = static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
  out[3] = static_cast<char>(0x80 | (cp & 0x3F));
  return 4;
}

}  // namespace ep
