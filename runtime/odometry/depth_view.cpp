#include "embodied/odometry/depth_view.h"

#include <cmath>

namespace ep::odometry {

Status check_depth_view(const DepthView& d, uint32_t max_width, uint32_t max_height) {
  if (!d.depth || d.width == 0 || d.height == 0)
    return Status(StatusCode::kInvalidArgument, "the frame has no depth image");
  if (d.width > max_width || d.height > max_height)
    return Status::error(StatusCode::kInvalidArgument, "a %ux%u depth image, capacity %ux%u", d.width, d.height,
                         max_width, max_height);
  const double v[] = {d.depth_shift, d.fx, d.fy, d.cx, d.cy};
  for (double x : v) {
    if (!std::isfinite(x)) return Status(StatusCode::kInvalidArgument, "depth scale or intrinsics not finite");
  }
  if (!(d.depth_shift > 0) || !(d.fx > 0) || !(d.fy > 0))
    return Status(StatusCode::kInvalidArgument, "depth scale and focal lengths must be positive");
  return Status::ok();
}

}  // namespace ep::odometry
