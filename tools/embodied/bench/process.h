// The helper programs `embodied bench` starts (the model generator, the PyTorch reference): run
// without a shell, their stdout sent to our stderr so that --json keeps stdout clean.
#pragma once

#include <string>
#include <vector>

#include "embodied/core/status.h"

namespace ep::cli {

// The project's source tree, where the Python tools are: $EP_SOURCE_DIR, else the tree it was
// built from.
std::string source_dir();

// Runs args[0] (a path) with the rest as arguments; its exit status.
Expected<int> run_process(const std::vector<std::string>& args);
// The same, an error naming `what` unless it exits 0.
Status run_checked(const std::vector<std::string>& args, const char* what);

}  // namespace ep::cli
