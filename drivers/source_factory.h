// Makes frame and pose sources from their URIs (see source_uri.h for the schemes).
#pragma once

#include <memory>
#include <string_view>

#include "embodied/drivers/frame_source.h"
#include "embodied/drivers/pose_source.h"
#include "embodied/drivers/recorded/recorded_sequence.h"

namespace ep::drivers {

struct SourceOptions {
  int64_t max_frames = -1;        // recordings: play at most this many; synthetic: the count (default 100)
  AxisAlignOption axis_align;     // explicit --axis-align / --up; kFromSource by default
};

// "source" (default), "identity", a path to a 4x4 text file, or 16 comma/space separated numbers.
Expected<AxisAlignOption> parse_axis_align_option(std::string_view text);
// Sets option.mode = kUp from "+z", "-y", "0,0,1", ...
Expected<AxisAlignOption> parse_up_option(std::string_view text);

// The source for a URI; nothing is opened yet (call open()). Unknown schemes, unknown options
// and drivers this build lacks are errors naming what was asked.
Expected<std::unique_ptr<FrameSource>> make_frame_source(std::string_view uri, const SourceOptions& options = {});

// tum:FILE, tum:- (stdin), tum:FIFO (a named pipe streams), matrices:FILE, fixed:[numbers].
Expected<std::unique_ptr<PoseSource>> make_pose_source(std::string_view uri);

}  // namespace ep::drivers
