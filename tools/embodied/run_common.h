// Pieces `embodied run` shares between its tasks (detect, ground, occupancy).
#pragma once

#include <cstdint>
#include <string>

#include "frame.h"
#include "perception/detector.h"
#include "tools/embodied/run_options.h"

namespace ep::cli {

// DUMP/frame_XXXXXX: where a continuous answer's dump goes.
std::string frame_dir(const std::string& dump, int64_t frame);

// `embodied run --task occupancy` (cmd_run_occupancy.cpp).
int run_occupancy(const RunOptions& o);

}  // namespace ep::cli
