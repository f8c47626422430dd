// Camera drivers whose libraries a robot may not have (OpenNI2, libcamera: some 20 shared
// libraries between them) are built as modules loaded when their scheme is first used, so that
// the binary starts without them and says what is missing when such a camera is asked for.
//
// A module exports one C function, `ep_camera_plugin`, returning its CameraPlugin. The table
// passes C++ types (unique_ptr, Expected, std::string), so a module works only with the binary
// of the same build: `build` must equal the loader's kCameraPluginBuild or the module is refused.
#pragma once

#include <cstdint>
#include <memory>

#include "embodied/core/status.h"
#include "embodied/drivers/frame_source.h"
#include "embodied/drivers/source_registry.h"
#include "embodied/drivers/source_uri.h"

namespace ep::drivers {

struct SourceOptions;

// The project version and the compiler that built it: what a module must share with the binary.
inline constexpr const char* kCameraPluginBuild = EP_PLUGIN_BUILD_ID;

struct CameraPlugin {
  const char* build;   // kCameraPluginBuild of the module's build
  const char* scheme;  // "openni2"
  Expected<std::unique_ptr<FrameSource>> (*make)(const SourceUri& uri, const SourceOptions& options);
  Expected<CameraList> (*list)();
  const char* (*library_version)();  // the driver library's version, for messages (may be null)
};

using CameraPluginEntry = const CameraPlugin* (*)();
inline constexpr const char* kCameraPluginSymbol = "ep_camera_plugin";

}  // namespace ep::drivers
