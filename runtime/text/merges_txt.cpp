#include "embodied/text/merges_txt.h"

#include <new>

#include "embodied/core/utf8.h"

namespace ep::text {

Expected<std::vector<MergeRule>> parse_merges_txt(std::string_view text) {
  if (Status st = validate_utf8(text); !st.is_ok()) return st.with_context("merges.txt");
  try {
    std::vector<MergeRule> rules;
    size_t line_no = 0;
    size_t pos = 0;
    while (pos < text.size()) {
      size_t end = text.find('\n', pos);
      if (end == std::string_view::npos) end = text.size();
      std::string_view line = text.substr(pos, end - pos);
      pos = end + 1;
      ++line_no;
      if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
      if (line.empty()) continue;
      if (line_no == 1 && line.starts_with("#version")) continue;
      const size_t space = line.find(' ');
      if (space == std::string_view::npos || space == 0 || space + 1 == line.size() ||
          line.find(' ', space + 1) != std::string_view::npos) {
        return Status::error(StatusCode::kCorruptData,
                             "merges.txt: line %zu is not two tokens separated by one space", line_no);
      }
      rules.push_back({std::string(line.substr(0, space)), std::string(line.substr(space + 1)), line_no});
    }
    return rules;
  } catch (const std::bad_alloc&) {
    return Status(StatusCode::kOutOfMemory, "merges.txt: out of memory while parsing");
  }
}

}  // namespace ep::text
