#include "tools/embodied/command.h"

#include <cstdio>

namespace ep::cli {

int fail(const char* command, const char* what, const Status& s) {
  if (what) std::fprintf(stderr, "embodied %s: %s: %s\n", command, what, s.message());
  else std::fprintf(stderr, "embodied %s: %s\n", command, s.message());
  return 1;
}

}  // namespace ep::cli
