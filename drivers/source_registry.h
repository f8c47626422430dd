// Every --source scheme in one table: the source factory makes sources through it
// (make_frame_source), `embodied devices` lists the cameras of the camera schemes through it, and
// help texts and error messages name the schemes from it. A new driver is one row here.
#pragma once

#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/drivers/frame_source.h"
#include "embodied/drivers/source_uri.h"

namespace ep::drivers {

struct SourceOptions;

enum class SourceKind { kRecording, kGenerated, kCamera };

// A camera present now, as `embodied devices` shows it.
struct CameraListing {
  std::string uri;          // the --source URI that opens it
  std::string description;  // what its driver says of it (may be empty)
};
struct CameraList {
  std::vector<CameraListing> cameras;
  std::string when_none;  // said when there are none ("none (no /dev/video* capture node)")
};

struct SourceScheme {
  const char* name;   // "v4l2"
  SourceKind kind;
  const char* usage;  // "v4l2:/dev/videoN[?depth=...]"
  const char* what;   // a few words ("a rendered room")
  // The source for a URI of this scheme; null when this build lacks the driver.
  Expected<std::unique_ptr<FrameSource>> (*make)(const SourceUri& uri, const SourceOptions& options);
  // Cameras: the heading of their list, the -dev package a build without the driver lacked, and
  // the devices present now (null when not built; an error when the driver itself does not start).
  const char* title = nullptr;
  const char* package = nullptr;
  Expected<CameraList> (*list)() = nullptr;
};

std::span<const SourceScheme> source_schemes();
const SourceScheme* find_source_scheme(std::string_view name);
// The usages of the schemes of one kind, ", "-separated.
std::string source_usages(SourceKind kind);

}  // namespace ep::drivers
