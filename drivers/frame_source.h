// FrameSource: where frames come from (cameras, recordings, the synthetic room).
//
// Life cycle: construct (cheap, no I/O) -> open(capacities) once, which does every allocation
// the source will ever need (device buffer rings, decode buffers, path lists) -> next() per
// frame, which fills a caller-owned Frame in place and allocates nothing in the project scope
// (codec and driver allocations are attributed by alloc::ScopeGuard) -> close() or destruction.
// Thread-safety: one thread at a time (the capture thread).
#pragma once

#include <chrono>
#include <cstdint>
#include <span>
#include <string>

#include "embodied/core/status.h"
#include "embodied/drivers/frame.h"

namespace ep::drivers {

struct SourceInfo {
  std::string uri;        // as given
  std::string kind;       // "v4l2", "openni2", "libcamera", "frames", "tum", "synthetic", ...
  std::string scene_name; // manifest name or folder name; may be empty
  bool live = false;      // a camera: frames arrive on their own clock and may be dropped
  int64_t frame_count = -1;  // frames next() will deliver; -1 for cameras
  uint32_t colour_width = 0, colour_height = 0;  // 0: no colour stream
  uint32_t depth_width = 0, depth_height = 0;    // 0: no depth stream
  uint32_t max_points = 0;                       // largest given-points count of any frame
  float depth_shift = 1000.f;
  bool provides_pose = false;  // frames carry cam2global from the source itself
  // The smallest capacities a Frame needs for this source (valid after open()).
  FrameCapacities capacities() const {
    return {colour_width, colour_height, depth_width, depth_height, max_points};
  }
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;

  // Opens the device or recording. `limits` are the largest frames the caller will provide:
  // a source whose frames would not fit fails with kCapacityExceeded, naming the size it needs.
  virtual Status open(const FrameCapacities& limits) = 0;

  // Fills `frame` with the next frame, waiting at most `timeout`.
  //   kOk: a frame; kTimeout: none arrived in time (try again); kCorruptData: this frame was
  //   broken and skipped (try again); kUnavailable: the stream ended or the camera is gone
  //   (cameras try to reconnect on later calls, with back-off); other codes: give up.
  virtual Status next(Frame& frame, std::chrono::milliseconds timeout) = 0;

  // Valid after a successful open().
  virtual const SourceInfo& info() const = 0;

  // Whole-scene points given by the source (manifest "points"), axis-aligned; empty when none.
  virtual std::span<const float> scene_points() const { return {}; }

  virtual void close() {}
};

}  // namespace ep::drivers
