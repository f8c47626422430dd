// Checks of names and text read from untrusted files.
#pragma once

#include <string_view>

namespace ep::model {

// Well-formed UTF-8 without NUL or other control characters below 0x20.
bool is_clean_utf8(std::string_view s);
// Only [A-Za-z0-9._-]: variant names, tensor names, keys, blob names.
bool is_identifier(std::string_view s);

}  // namespace ep::model
