// Pieces `embodied run` shares between its tasks (detect, occupancy).
#pragma once

#include <cstdint>
#include <string>

#include "frame.h"
#include "perception/detector.h"
#include "tools/embodied/run_options.h"

namespace ep::cli {

// A captured frame as the pipelines take it (pointers into the frame; valid while it is).
perception::FrameInput to_input(const drivers::Frame& f);
// DUMP/frame_XXXXXX: where a continuous answer's dump goes.
std::string frame_dir(const std::string& dump, int64_t frame);

// `embodied run --task occupancy` (cmd_run_occupancy.cpp).
int run_occupancy(const RunOptions& o);

}  // namespace ep::cli
