// The scene manifest (docs/scene-manifest.md, version 1) read into a RecordedSequence.
// JSON parsing goes through nlohmann::json with every exception caught here.
#pragma once

#include <string>
#include <string_view>

#include "embodied/drivers/recorded/recorded_sequence.h"

namespace ep::drivers {

// `base_dir` resolves the relative paths; files are not touched here (the source opens them).
Expected<RecordedSequence> parse_manifest(std::string_view json_text, const std::string& base_dir,
                                          const char* what);
Expected<RecordedSequence> read_manifest(const std::string& path);

}  // namespace ep::drivers
