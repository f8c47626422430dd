// Poses from a live stream of TUM lines ("timestamp tx ty tz qx qy qz qw"), read from stdin
// (path "-") or a named pipe / file by a reader thread: a robot's odometry.
//
// The reader keeps the newest `capacity` samples in a fixed ring (allocated at open). pose_at()
// waits (up to its timeout) until a sample at or after the frame's time has arrived, then
// interpolates between the bracketing samples. Malformed lines are counted and skipped.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "embodied/drivers/pose/tum_trajectory.h"
#include "embodied/drivers/pose_source.h"

namespace ep::drivers {

class TumStreamPoseSource final : public PoseSource {
 public:
  TumStreamPoseSource(std::string path, PoseConvention convention, size_t capacity = 4096);
  ~TumStreamPoseSource() override;
  Status open() override;
  Expected<PoseSample> pose_at(double timestamp, uint64_t frame_index, std::chrono::milliseconds timeout) override;
  const char* describe() const override { return describe_.c_str(); }

  uint64_t lines_accepted() const { return accepted_.load(); }
  uint64_t lines_rejected() const { return rejected_.load(); }
  void stop();

 private:
  void reader_loop();
  void handle_line(const char* line, size_t length);
  bool find_bracket(double t, TumPose* a, TumPose* b) const;  // under mutex_

  std::string path_;
  std::string describe_;
  PoseConvention convention_;
  int fd_ = -1;
  bool owns_fd_ = false;
  std::vector<TumPose> ring_;
  size_t head_ = 0;   // next write position
  size_t count_ = 0;
  bool ended_ = false;
  mutable std::mutex mutex_;
  std::condition_variable arrived_;
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> accepted_{0}, rejected_{0};
  std::thread reader_;
};

}  // namespace ep::drivers
