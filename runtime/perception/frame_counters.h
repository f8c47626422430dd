// The counters every pipeline keeps over its frames (cumulative since create()).
#pragma once

#include <cstdint>

namespace ep::perception {

struct FrameCounters {
  uint64_t frames = 0;
  uint64_t refused_frames = 0;
  uint64_t frames_without_depth = 0;
  uint64_t voxel_overflow = 0;      // points or voxels dropped because a capacity was full
  uint64_t voxels_evicted = 0;      // voxels the rolling map removed (perception/voxel_set.h)
  uint64_t full_recomputes = 0;     // frames whose sparse network was recomputed in full
};
using DetectorCounters = FrameCounters;

}  // namespace ep::perception
