#include "embodied/session/frame_input.h"

namespace ep::session {
namespace {

// The pipelines take row-major float64 storage; Eigen's Matrix4d is column-major.
std::array<double, 16> to_array(const Eigen::Matrix4d& m) {
  std::array<double, 16> a;
  Eigen::Map<Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(a.data()) = m;
  return a;
}

}  // namespace

perception::FrameInput to_frame_input(const drivers::Frame& f) {
  perception::FrameInput in;
  in.bgr = f.colour();
  in.width = f.colour_width;
  in.height = f.colour_height;
  in.stride = size_t(f.colour_width) * 3;
  in.depth = f.has_depth() ? f.depth() : nullptr;
  in.depth_width = f.depth_width;
  in.depth_height = f.depth_height;
  in.depth_shift = f.depth_shift;
  if (f.has_points) {
    in.points = f.points().data();
    in.point_count = f.point_count;
  }
  in.cam2img = to_array(f.cam2img);
  in.depth_cam2img = to_array(f.depth_cam2img);
  in.cam2global = to_array(f.cam2global);
  in.pose_valid = f.pose == drivers::PoseState::kMeasured || f.pose == drivers::PoseState::kEstimated;
  in.axis_align = to_array(f.axis_align);
  in.timestamp = f.timestamp;
  in.has_timestamp = f.has_timestamp;
  in.index = static_cast<int64_t>(f.index);
  return in;
}

}  // namespace ep::session
