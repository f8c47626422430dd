// The model `embodied run --task detect` uses without --model once the package is installed: a
// seeded random tiny detection model (the demo model) among the installed model definitions.
// It is looked up beside the executable (<bindir>/../share/embodied-perceptron/models), so an
// installed tree finds its own copy wherever it was installed; a build tree has none.
#pragma once

#include <string>

namespace ep::cli {

// The demo model's path when it is installed beside this executable, else "".
std::string installed_demo_model();

}  // namespace ep::cli
