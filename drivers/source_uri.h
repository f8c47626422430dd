// Source URIs: "scheme:path?key=value&key=value".
//
//   frame sources: manifest:PATH  frames:DIR  scannet:DIR  tum:DIR  demo:DIR
//                  v4l2:/dev/videoN[?depth=/dev/videoM]  openni2:[URI]  libcamera:[ID]
//                  synthetic:[?frames=N&rooms=K&width=W&height=H&live=1&fps=F]
//   pose sources:  tum:FILE  tum:-  (stdin)  tum:FIFO  matrices:FILE  fixed:[16 or 7 numbers]
//                  each with ?convention=optical|body
// Each scheme accepts its own keys; an unknown key is an error naming the keys it accepts.
#pragma once

#include <initializer_list>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "embodied/core/status.h"

namespace ep::drivers {

struct SourceUri {
  std::string text;    // the whole URI as given
  std::string scheme;  // before the first ':'
  std::string path;    // between ':' and '?'
  std::vector<std::pair<std::string, std::string>> params;

  const std::string* param(std::string_view key) const;
  // Only `allowed` keys may appear (a message lists them otherwise).
  Status check_keys(std::initializer_list<const char*> allowed) const;
  // Typed lookups: the default when the key is absent, an error when it does not parse.
  Expected<long long> int_param(std::string_view key, long long fallback, long long lo, long long hi) const;
  Expected<double> double_param(std::string_view key, double fallback) const;
  Expected<bool> bool_param(std::string_view key, bool fallback) const;
};

Expected<SourceUri> parse_source_uri(std::string_view text);

}  // namespace ep::drivers
