// Finds and loads a camera driver module (plugin/camera_plugin.h) once per process.
//
// Searched: the folder $EP_DRIVER_PLUGIN_DIR when it is set, otherwise the build tree's plugin
// folder (a binary run from its build; left out when built with EP_BUILD_TREE_PATHS off, as the
// packages are), then the installed one (<libdir>/embodied-perceptron). The module is
// libep_camera_<scheme>.so. A module that is absent, whose libraries are missing, or that comes
// from another build is refused with kUnsupported and the reason (the dynamic loader's words).
#pragma once

#include <string>

#include "embodied/core/status.h"
#include "embodied/drivers/plugin/camera_plugin.h"

namespace ep::drivers {

Expected<const CameraPlugin*> load_camera_plugin(const std::string& scheme);

// The folders searched, in order (for messages and `embodied devices`).
std::string camera_plugin_search_path();

}  // namespace ep::drivers
