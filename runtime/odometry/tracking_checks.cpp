#include "embodied/odometry/tracking_checks.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace ep::odometry {

Status check_tracking(const TrackingBounds& b, const IcpOutcome& o) {
  if (o.valid_source < b.min_inliers)
    return Status::error(StatusCode::kOutOfRange, "tracking lost: %llu pixels with depth and a normal (need %u)",
                         (unsigned long long)o.valid_source, b.min_inliers);
  const double fraction = double(o.inliers) / double(o.valid_source);
  if (o.inliers < b.min_inliers || fraction < b.min_inlier_fraction)
    return Status::error(StatusCode::kOutOfRange,
                         "tracking lost: %llu of %llu pixels match the model (%.0f %%; need %u and %.0f %%)",
                         (unsigned long long)o.inliers, (unsigned long long)o.valid_source, 100 * fraction,
                         b.min_inliers, 100 * b.min_inlier_fraction);
  if (!(o.rms_m <= b.max_rms_m))
    return Status::error(StatusCode::kOutOfRange, "tracking lost: residual %.1f mm over %.1f mm", o.rms_m * 1e3,
                         b.max_rms_m * 1e3);
  const double frames = std::max<uint32_t>(o.frames_since_tracked, 1);
  const double step_m = o.step.topRightCorner<3, 1>().norm();
  const double cos_angle = std::clamp((o.step.topLeftCorner<3, 3>().trace() - 1.0) / 2.0, -1.0, 1.0);
  const double step_deg = std::acos(cos_angle) * 180.0 / std::numbers::pi;
  if (!(step_m <= b.max_step_m * frames) || !(step_deg <= b.max_step_deg * frames))
    return Status::error(StatusCode::kOutOfRange,
                         "tracking lost: a step of %.3f m and %.1f degrees in %u frames (bound %.2f m, %.0f degrees a "
                         "frame)",
                         step_m, step_deg, o.frames_since_tracked, b.max_step_m, b.max_step_deg);
  return Status::ok();
}

}  // namespace ep::odometry
