// A parser for merges.txt: an optional "#version" first line, then one merge a line, written
// "left right" in the byte-to-unicode alphabet, in rank order (line order). Used at start-up
// only; it allocates.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "embodied/core/status.h"

namespace ep::text {

struct MergeRule {
  std::string left;   // UTF-8, as written
  std::string right;
  size_t line = 0;    // 1-based, for messages
};

// Rules in rank order. Blank lines are skipped; a line that is not two non-empty parts
// separated by one space, or text that is not UTF-8, is refused with its line number.
Expected<std::vector<MergeRule>> parse_merges_txt(std::string_view text);

}  // namespace ep::text
