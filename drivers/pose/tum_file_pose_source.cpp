#include "embodied/drivers/pose/tum_file_pose_source.h"

#include "embodied/drivers/pose/convention.h"
#include "embodied/drivers/pose/pose_validation.h"
#include "embodied/drivers/recorded/text_numbers.h"

namespace ep::drivers {

TumFilePoseSource::TumFilePoseSource(std::string path, PoseConvention convention, double max_gap_s)
    : path_(std::move(path)), describe_("tum:" + path_), convention_(convention), max_gap_s_(max_gap_s) {}

Status TumFilePoseSource::open() {
  EP_ASSIGN_OR_RETURN(std::string text, text::read_text_file(path_));
  EP_ASSIGN_OR_RETURN(trajectory_, parse_tum_trajectory(text, path_.c_str()));
  return Status::ok();
}

Expected<PoseSample> TumFilePoseSource::pose_at(double timestamp, uint64_t, std::chrono::milliseconds) {
  EP_ASSIGN_OR_RETURN(Eigen::Matrix4d m, interpolate_tum(trajectory_, timestamp, 1e-6, max_gap_s_));
  PoseSample s;
  s.cam2global = to_camera_pose(m, convention_);
  EP_RETURN_IF_ERROR(validate_pose(s.cam2global, "trajectory pose"));
  return s;
}

}  // namespace ep::drivers
