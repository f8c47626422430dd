// The `grounding` member of an `embodied run --task ground` answer: one object per prompt, in
// the order given,
//
//   {"prompt":"find the chair ...","tokens":[0,26559,...,2],
//    "box":{"center":[x,y,z],"size":[dx,dy,dz],"euler_zxy":[a,b,g]},"score":0.61,
//    "topk":[{"center":[...],"size":[...],"euler_zxy":[...],"score":0.55},...],
//    "truncated":false,"latency_ms":{"tokenizer":ms,"text_encoder":ms,"decoder":ms,"host":ms}}
//
// and for a prompt that could not be answered (invalid UTF-8, no scene yet) the same keys with
// "box":null, "score":null, empty lists and an "error" message. A prompt that is not valid UTF-8
// is written with U+FFFD for each invalid byte (JSON text is UTF-8). Written into caller
// buffers, no heap (io/json_writer.h).
#pragma once

#include <cstddef>
#include <span>
#include <string_view>

#include "embodied/core/status.h"
#include "embodied/perception/grounder.h"

namespace ep::perception {

struct GroundingPromptAnswer {
  std::string_view prompt;
  const GroundingResult* result = nullptr;  // null: `error` says why
  std::string_view error;
};

// An upper bound of the bytes one prompt adds (for sizing the buffers at start-up).
size_t grounding_json_bytes(size_t prompt_bytes, size_t error_bytes, uint32_t top_k);

// Writes the JSON array into `out` (no newline, no NUL); `scratch` holds a prompt's sanitised
// copy (3 bytes per prompt byte). kCapacityExceeded when either does not suffice.
Expected<size_t> write_grounding_json(std::span<const GroundingPromptAnswer> prompts, std::span<char> scratch,
                                      std::span<char> out);

}  // namespace ep::perception
