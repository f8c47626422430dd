#include <cstdio>

#include "tools/embodied/command.h"

namespace ep::cli {

int cmd_bench(int argc, char** argv) {
  std::fprintf(stderr, "embodied bench: not implemented yet\n");
  return 2;
}

}  // namespace ep::cli
