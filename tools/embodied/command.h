// Subcommands of the `embodied` tool. Each lives in its own cmd_<name>.cpp and returns the
// process exit code (0 on success; non-zero with a one-line reason on stderr otherwise).
#pragma once

#include "embodied/core/status.h"

namespace ep::cli {

int cmd_run(int argc, char** argv);
int cmd_inspect(int argc, char** argv);
int cmd_devices(int argc, char** argv);
int cmd_bench(int argc, char** argv);

// "embodied COMMAND: WHAT: reason" on stderr ("embodied COMMAND: reason" when WHAT is null: the
// reason says what failed); returns the exit code 1.
int fail(const char* command, const char* what, const Status& s);

}  // namespace ep::cli
