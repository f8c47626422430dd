// libcamera:[ID][?width=&height=&buffers=]
//
// Colour capture through libcamera with a fixed set of buffers allocated at open (one
// FrameBufferAllocator set, mapped once) and one Request per buffer, created once and reused.
// Completed requests are handed from libcamera's thread to next() through a fixed ring.
// Written against the 0.0.x API (Debian 12 ships 0.0.3) and guarded by libcamera/version.h:
// other versions build a stub whose open() says so. No depth: libcamera serves colour cameras.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "embodied/drivers/frame_source.h"
#include "embodied/drivers/source_factory.h"
#include "embodied/drivers/source_uri.h"

namespace ep::drivers {

struct LibcameraOptions {
  std::string camera_id;  // empty: the first camera
  uint32_t width = 640, height = 480;
  uint32_t buffers = 4;
};

class LibcameraSource final : public FrameSource {
 public:
  LibcameraSource(std::string uri, LibcameraOptions options);
  ~LibcameraSource() override;
  Status open(const FrameCapacities& limits) override;
  Status next(Frame& frame, std::chrono::milliseconds timeout) override;
  const SourceInfo& info() const override { return info_; }
  void close() override;

  struct Impl;

 private:
  std::string uri_;
  LibcameraOptions options_;
  SourceInfo info_;
  std::unique_ptr<Impl> impl_;
};

Expected<std::unique_ptr<FrameSource>> make_libcamera_source(const SourceUri& uri, const SourceOptions& options);

// The cameras libcamera sees (for `embodied devices`); an error if the manager does not start.
Expected<std::vector<std::string>> list_libcamera_cameras();
// "0.0.3" of the headers this was built with.
const char* libcamera_build_version();

}  // namespace ep::drivers
