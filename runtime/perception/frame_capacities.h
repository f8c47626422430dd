// What a pipeline's front end is planned for at start-up: the view window, the largest images,
// the per-view point budget and the accumulated voxel set. Every buffer is sized from these;
// beyond them a frame is refused or the excess is dropped and counted, never grown.
#pragma once

#include <cstdint>

namespace ep::perception {

struct FrameCapacities {
  uint32_t window_views = 50;        // continuous: views kept for fusion; multiview: views per answer
  uint32_t image_width = 640, image_height = 480;  // largest colour image
  uint32_t depth_width = 640, depth_height = 480;  // largest depth image
  uint32_t points_per_frame = 10000;  // per-view point budget (the official sample size)
  uint32_t scene_points = 100000;     // multiview: the scene sample over all views
  uint32_t voxels = 500000;           // rows of the voxel set (continuous: accumulated)
  float surface_m2 = 100.f;           // sizes the coarser sparse levels (nets::level_capacities)
};

}  // namespace ep::perception
