// Per-frame 4x4 camera-to-world matrices, one after another in one text file (4 rows each,
// blank or '#' lines between them allowed): frame i takes matrix i.
#pragma once

#include <Eigen/Core>

#include <string>
#include <string_view>
#include <vector>

#include "embodied/drivers/pose_source.h"

namespace ep::drivers {

Expected<std::vector<Eigen::Matrix4d>> parse_matrix_list(std::string_view text, const char* what);

class MatrixListPoseSource final : public PoseSource {
 public:
  MatrixListPoseSource(std::string path, PoseConvention convention);
  Status open() override;
  Expected<PoseSample> pose_at(double timestamp, uint64_t frame_index, std::chrono::milliseconds timeout) override;
  const char* describe() const override { return describe_.c_str(); }

 private:
  std::string path_;
  std::string describe_;
  PoseConvention convention_;
  std::vector<Eigen::Matrix4d> poses_;
};

// The same pose for every frame (a fixed camera mounting).
class FixedPoseSource final : public PoseSource {
 public:
  explicit FixedPoseSource(const Eigen::Matrix4d& cam2global) : pose_(cam2global) {}
  Status open() override;
  Expected<PoseSample> pose_at(double, uint64_t, std::chrono::milliseconds) override;
  const char* describe() const override { return "fixed pose"; }

 private:
  Eigen::Matrix4d pose_;
};

}  // namespace ep::drivers
