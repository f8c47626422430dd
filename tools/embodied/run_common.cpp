#include "tools/embodied/run_common.h"

#include <cstdio>

namespace ep::cli {

std::string frame_dir(const std::string& dump, int64_t frame) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "/frame_%06lld", static_cast<long long>(frame));
  return dump + buf;
}

}  // namespace ep::cli
