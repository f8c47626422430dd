// Checks of names and text read from untrusted files.
#pragma once

#include <string_view>

namespace ep::model {

// Strict UTF-8 (core/utf8.h) without NUL, other control characters below 0x20, or DEL.
bool is_clean_utf8(std::string_view s);
// Only [A-Za-z0-9._-]: variant names, tensor names, keys, blob names.
bool is_identifier(std::string_view s);

}  // namespace ep::model
