// A pipeline's view of a captured frame (no copy: the input points into the frame's buffers).
#pragma once

#include "frame.h"
#include "perception/frame_input.h"

namespace ep::cli {

perception::FrameInput to_frame_input(const drivers::Frame& f);

}  // namespace ep::cli
