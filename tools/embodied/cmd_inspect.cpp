#include <cstdio>

#include "tools/embodied/command.h"

namespace ep::cli {

int cmd_inspect(int argc, char** argv) {
  std::fprintf(stderr, "embodied inspect: not implemented yet\n");
  return 2;
}

}  // namespace ep::cli
