// The counters every pipeline keeps over its frames (cumulative since create()).
#pragma once

#include <cstdint>

namespace ep::perception {

struct FrameCounters {
  uint64_t frames = 0;
  uint64_t refused_frames = 0;
  uint64_t frames_without_depth = 0;
  uint64_t voxel_overflow = 0;      // points or voxels dropped because a capacity was full
};
using DetectorCounters = FrameCounters;

}  // namespace ep::perception
