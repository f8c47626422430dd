#include "embodied/drivers/pose/matrix_list_pose_source.h"

#include <cmath>

#include "embodied/drivers/pose/convention.h"
#include "embodied/drivers/pose/pose_validation.h"
#include "embodied/drivers/recorded/text_numbers.h"

namespace ep::drivers {

Expected<std::vector<Eigen::Matrix4d>> parse_matrix_list(std::string_view text, const char* what) {
  std::vector<Eigen::Matrix4d> out;
  text::LineReader lines(text);
  std::string_view line;
  Eigen::Matrix4d m;
  int row = 0;
  while (lines.next(&line)) {
    if (text::is_blank_or_comment(line)) continue;
    double v[4];
    int count = 0;
    if (!text::parse_numbers(line, v, 4, &count) || count != 4)
      return Status::error(StatusCode::kCorruptData, "%s: line %zu: a matrix row of 4 numbers expected", what,
                           lines.line_number());
    for (int c = 0; c < 4; ++c) m(row, c) = v[c];
    if (++row == 4) {
      out.push_back(m);
      row = 0;
    }
  }
  if (row != 0)
    return Status::error(StatusCode::kCorruptData, "%s: the last matrix has %d of 4 rows", what, row);
  if (out.empty()) return Status::error(StatusCode::kCorruptData, "%s: no matrices", what);
  return out;
}

MatrixListPoseSource::MatrixListPoseSource(std::string path, PoseConvention convention)
    : path_(std::move(path)), describe_("matrices:" + path_), convention_(convention) {}

Status MatrixListPoseSource::open() {
  EP_ASSIGN_OR_RETURN(std::string text, text::read_text_file(path_));
  EP_ASSIGN_OR_RETURN(poses_, parse_matrix_list(text, path_.c_str()));
  return Status::ok();
}

Expected<PoseSample> MatrixListPoseSource::pose_at(double, uint64_t frame_index, std::chrono::milliseconds) {
  if (frame_index >= poses_.size())
    return Status::error(StatusCode::kNotFound, "%s holds %zu matrices, frame %llu has none", path_.c_str(),
                         poses_.size(), (unsigned long long)frame_index);
  PoseSample s;
  s.cam2global = to_camera_pose(poses_[frame_index], convention_);
  EP_RETURN_IF_ERROR(validate_pose(s.cam2global, "matrix pose"));
  return s;
}

Status FixedPoseSource::open() { return validate_pose(pose_, "fixed pose"); }

Expected<PoseSample> FixedPoseSource::pose_at(double, uint64_t, std::chrono::milliseconds) {
  PoseSample s;
  s.cam2global = pose_;
  return s;
}

}  // namespace ep::drivers
