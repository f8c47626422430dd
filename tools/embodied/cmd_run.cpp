#include <cstdio>

#include "tools/embodied/command.h"

namespace ep::cli {

int cmd_run(int argc, char** argv) {
  std::fprintf(stderr, "embodied run: not implemented yet\n");
  return 2;
}

}  // namespace ep::cli
