// Poses from a TUM trajectory file, interpolated to each frame's timestamp (linear position,
// slerp rotation). The whole file is read at open().
#pragma once

#include <string>
#include <vector>

#include "embodied/drivers/pose/tum_trajectory.h"
#include "embodied/drivers/pose_source.h"

namespace ep::drivers {

class TumFilePoseSource final : public PoseSource {
 public:
  // max_gap_s: bracketing samples further apart than this give no pose (0: no limit).
  TumFilePoseSource(std::string path, PoseConvention convention, double max_gap_s = 0.5);
  Status open() override;
  Expected<PoseSample> pose_at(double timestamp, uint64_t frame_index, std::chrono::milliseconds timeout) override;
  const char* describe() const override { return describe_.c_str(); }
  const std::vector<TumPose>& trajectory() const { return trajectory_; }

 private:
  std::string path_;
  std::string describe_;
  PoseConvention convention_;
  double max_gap_s_;
  std::vector<TumPose> trajectory_;
};

}  // namespace ep::drivers
