// How a pipeline answers: continuous (one answer per frame over an incremental scene state) or
// multi-view (views are stored, one answer per finish()). The detector and the grounder call it
// DetectionMode, the occupancy predictor OccupancyMode.
#pragma once

#include <cstdint>

namespace ep::perception {

enum class PipelineMode : uint8_t { kMultiview, kContinuous };
using DetectionMode = PipelineMode;
using OccupancyMode = PipelineMode;

}  // namespace ep::perception
