#include "tools/embodied/command.h"

#include <cstdio>

namespace ep::cli {

int fail(const char* command, const char* what, const Status& s) {
  std::fprintf(stderr, "embodied %s: %s: %s\n", command, what, s.message());
  return 1;
}

}  // namespace ep::cli
