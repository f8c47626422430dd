// A captured frame (drivers/) as a pipeline's input (no copy: the input points into the frame's buffers).
#pragma once

#include "embodied/drivers/frame.h"
#include "embodied/perception/frame_input.h"

namespace ep::session {

perception::FrameInput to_frame_input(const drivers::Frame& f);

}  // namespace ep::session
