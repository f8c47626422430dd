// openni2:[URI][?width=&height=&fps=&registration=0|1&colour=0|1&max_skew_ms=]
//
// Depth (and colour when the device has it) through OpenNI2: the first device when no URI is
// given. Mirroring is switched off; depth-to-colour registration is switched on when the device
// supports it (then both frames share the colour intrinsics). Intrinsics come from the
// streams' fields of view. A disconnect (OpenNI's listener, or a stream that stops) gives
// kUnavailable, and later calls reopen the device with back-off.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "embodied/drivers/frame_source.h"
#include "embodied/drivers/source_factory.h"
#include "embodied/drivers/source_uri.h"

namespace ep::drivers {

struct OpenNi2Options {
  std::string device_uri;  // empty: the first device
  uint32_t width = 640, height = 480;
  int fps = 30;
  bool registration = true;  // when supported
  bool colour = true;        // when the device has a colour sensor
  double max_skew_s = 0.034; // depth and colour frames further apart than this are not paired
};

class OpenNi2Source final : public FrameSource {
 public:
  OpenNi2Source(std::string uri, OpenNi2Options options);
  ~OpenNi2Source() override;
  Status open(const FrameCapacities& limits) override;
  Status next(Frame& frame, std::chrono::milliseconds timeout) override;
  const SourceInfo& info() const override { return info_; }
  void close() override;

  bool registration_enabled() const;
  bool mirroring_enabled() const;
  uint64_t disconnects() const;

  struct Impl;

 private:
  std::string uri_;
  OpenNi2Options options_;
  SourceInfo info_;
  std::unique_ptr<Impl> impl_;
};

Expected<std::unique_ptr<FrameSource>> make_openni2_source(const SourceUri& uri, const SourceOptions& options);

struct OpenNi2DeviceDescription {
  std::string uri, name, vendor;
};
// Initialises OpenNI2 and lists its devices (for `embodied devices`); an error when OpenNI2
// itself does not start.
Expected<std::vector<OpenNi2DeviceDescription>> list_openni2_devices();

}  // namespace ep::drivers
