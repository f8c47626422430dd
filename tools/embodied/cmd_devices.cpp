#include <cstdio>

#include "tools/embodied/command.h"

namespace ep::cli {

int cmd_devices(int argc, char** argv) {
  std::fprintf(stderr, "embodied devices: not implemented yet\n");
  return 2;
}

}  // namespace ep::cli
