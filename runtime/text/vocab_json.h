// The reader of vocab.json (nlohmann's SAX parser, no document built): one JSON object mapping
// strings to non-negative integers, as RoBERTa and GPT-2 tokenizer folders publish it. Strings
// may use every JSON escape, \uXXXX with surrogate pairs included; the raw bytes must be valid
// UTF-8. Anything else (nesting, other value types, fractions, duplicate keys) is refused with
// the byte offset.
// Used at start-up only; it allocates.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "embodied/core/status.h"

namespace ep::text {

struct VocabEntry {
  std::string key;  // UTF-8, escapes resolved
  int32_t id = 0;
};

// Entries in file order. Ids are checked to be below 2^31; uniqueness is the caller's concern.
Expected<std::vector<VocabEntry>> parse_vocab_json(std::string_view json);

}  // namespace ep::text
