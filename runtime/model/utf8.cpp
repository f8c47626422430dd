#include "embodied/model/utf8.h"

#include <cstdint>

#include "embodied/core/utf8.h"

namespace ep::model {

bool is_clean_utf8(std::string_view s) {
  for (char c : s) {
    if (static_cast<uint8_t>(c) < 0x20 || c == 0x7f) return false;
  }
  return validate_utf8(s).is_ok();  // the one strict check (core/utf8.h)
}

bool is_identifier(std::string_view s) {
  if (s.empty()) return false;
  for (char c : s) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' ||
                    c == '_' || c == '-';
    if (!ok) return false;
  }
  return true;
}

}  // namespace ep::model
