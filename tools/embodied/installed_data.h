// What an installed `embodied` finds beside itself in <bindir>/../share/embodied-perceptron: the
// model definitions and the demo model (package embodied-perceptron), the scripts under tools/
// (package embodied-perceptron-tools), laid out as in the source tree. Looking relative to the
// executable lets an installed tree find its own copy wherever it was installed; a build tree
// has none.
#pragma once

#include <string>

namespace ep::cli {

// <bindir>/../share/embodied-perceptron when that directory exists, else "".
std::string installed_data_dir();

// The model `embodied run --task detect` uses without --model: a seeded random tiny detection
// network (models/demo-detection.epm) when it is installed, else "".
std::string installed_demo_model();

}  // namespace ep::cli
