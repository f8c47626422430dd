#include "embodied/perception/frame_checks.h"

#include <cmath>

#include "embodied/perception/view_geometry.h"

namespace ep::perception {

Status check_frame_input(const FrameInput& f, const FrameLimits& cap) {
  if (!f.bgr || !f.width || !f.height || f.stride < size_t(f.width) * 3) {
    return Status(StatusCode::kInvalidArgument, "frame has no colour image");
  }
  if (f.width > cap.image_width || f.height > cap.image_height) {
    return Status::error(StatusCode::kInvalidArgument, "colour image %ux%u exceeds the planned %ux%u", f.width, f.height,
                         cap.image_width, cap.image_height);
  }
  if (!f.pose_valid) return Status(StatusCode::kInvalidArgument, "frame has no valid camera pose");
  EP_RETURN_IF_ERROR(check_rigid(f.cam2global, 1e-3, "camera pose"));
  for (double v : f.axis_align) {
    if (!std::isfinite(v)) return Status(StatusCode::kInvalidArgument, "axis-align matrix has a non-finite entry");
  }
  for (double v : f.cam2img) {
    if (!std::isfinite(v)) return Status(StatusCode::kInvalidArgument, "intrinsics have a non-finite entry");
  }
  if (cap.explicit_points) {
    if (f.point_count > cap.points_per_frame) {
      return Status::error(StatusCode::kCapacityExceeded, "%u points exceed the planned %u per frame", f.point_count,
                           cap.points_per_frame);
    }
    if (f.point_count && !f.points) return Status(StatusCode::kInvalidArgument, "frame points missing");
    for (uint32_t i = 0; i < f.point_count * 3; ++i) {
      if (!std::isfinite(f.points[i])) return Status(StatusCode::kInvalidArgument, "a point is not finite");
    }
  } else {
    if (!f.depth || !f.depth_width || !f.depth_height) return Status(StatusCode::kInvalidArgument, "frame has no depth");
    if (f.depth_width > cap.depth_width || f.depth_height > cap.depth_height) {
      return Status::error(StatusCode::kInvalidArgument, "depth image %ux%u exceeds the planned %ux%u", f.depth_width,
                           f.depth_height, cap.depth_width, cap.depth_height);
    }
    if (!(f.depth_shift > 0)) return Status(StatusCode::kInvalidArgument, "depth_shift must be positive");
  }
  return Status::ok();
}

}  // namespace ep::perception

namespace ep::perception {

Status FrameGate::check(const FrameInput& f) const {
  EP_RETURN_IF_ERROR(check_frame_input(f, limits_));
  if (f.has_timestamp && have_timestamp_ && f.timestamp < last_timestamp_) {
    return Status::error(StatusCode::kInvalidArgument, "timestamp %.6f goes back (last %.6f)", f.timestamp, last_timestamp_);
  }
  return Status::ok();
}

void FrameGate::accept(const FrameInput& f) {
  if (!f.has_timestamp) return;
  have_timestamp_ = true;
  last_timestamp_ = f.timestamp;
}

}  // namespace ep::perception
