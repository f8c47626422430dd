// The checks every pipeline makes on a frame before it touches any state: a colour image within
// the planned size, a valid (finite, rigid) pose, finite intrinsics and axis alignment, and either
// explicit finite points within the per-frame budget or a depth image within the planned size;
// and timestamps that never go back (FrameGate).
#pragma once

#include <cstdint>

#include "embodied/core/status.h"
#include "embodied/perception/frame_input.h"

namespace ep::perception {

struct FrameLimits {
  uint32_t image_width = 0, image_height = 0;
  uint32_t depth_width = 0, depth_height = 0;
  uint32_t points_per_frame = 0;
  bool explicit_points = false;  // frames bring their points; no depth is read
};

// kInvalidArgument (or kCapacityExceeded for too many points) with a message naming the fault.
Status check_frame_input(const FrameInput& f, const FrameLimits& limits);

// check_frame_input, then the frame's timestamp against the last accepted one: check() changes
// nothing; accept() records a frame that was taken.
class FrameGate {
 public:
  FrameGate() = default;
  explicit FrameGate(const FrameLimits& limits) : limits_(limits) {}
  Status check(const FrameInput& f) const;
  void accept(const FrameInput& f);
  const FrameLimits& limits() const { return limits_; }

 private:
  FrameLimits limits_;
  bool have_timestamp_ = false;
  double last_timestamp_ = 0;
};

}  // namespace ep::perception
