// --trajectory-out: the camera-to-world pose of every frame the loop used, one TUM line each
// ("timestamp tx ty tz qx qy qz qw"), whatever the pose source; a frame without a pose is a
// '#' comment line naming it and why, which TUM readers skip. Written through one descriptor
// opened at start-up, a line per write(2): no heap in the frame loop, and a line is whole on
// disk as soon as it is written.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <string>

#include "embodied/core/status.h"

namespace ep::drivers {

class TrajectoryWriter {
 public:
  TrajectoryWriter() = default;
  ~TrajectoryWriter();
  TrajectoryWriter(const TrajectoryWriter&) = delete;
  TrajectoryWriter& operator=(const TrajectoryWriter&) = delete;

  // Creates (truncates) `path`; "-" is stdout.
  Status open(const std::string& path);
  bool is_open() const { return fd_ >= 0; }
  Status write_pose(double timestamp, const Eigen::Matrix4d& cam2world);
  Status write_missing(uint64_t frame, double timestamp, const char* reason);
  Status close();
  uint64_t poses() const { return poses_; }

 private:
  Status write_all(const char* data, size_t bytes);
  int fd_ = -1;
  bool own_ = false;
  std::string path_;
  uint64_t poses_ = 0;
};

}  // namespace ep::drivers
