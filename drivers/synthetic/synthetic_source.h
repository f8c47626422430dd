// synthetic: the generated RGB-D room sequence (no files, no cameras).
//
// 640x480 by default, depth in millimetres, exact camera-to-world poses along a smooth loop,
// 100 frames unless told otherwise. With rooms = K (synthetic:?rooms=K) the frames are a walk
// through K rooms in a row instead (synthetic/room_scene.h walk_scene, walk_pose). Its raw world is the aligned room moved by a fixed rigid
// transform, and the frames carry the axis-align matrix that undoes it (floor at z = 0).
// live = true paces frames at `fps` on the wall clock and reports the source as live (for
// exercising drop-oldest queues); otherwise frames come as fast as they are asked for.
#pragma once

#include <chrono>
#include <cstdint>

#include "embodied/drivers/frame_source.h"
#include "embodied/drivers/synthetic/room_scene.h"

namespace ep::drivers {

struct SyntheticOptions {
  uint64_t frames = 100;
  uint32_t width = 640;
  uint32_t height = 480;
  bool live = false;
  double fps = 30.0;
  uint32_t rooms = 0;  // 0: the one room and its loop; K >= 1: the walk through K rooms
};

class SyntheticSource final : public FrameSource {
 public:
  SyntheticSource(std::string uri, SyntheticOptions options);
  Status open(const FrameCapacities& limits) override;
  Status next(Frame& frame, std::chrono::milliseconds timeout) override;
  const SourceInfo& info() const override { return info_; }

  // The raw-world -> aligned-world matrix every frame carries.
  static Eigen::Matrix4d axis_align_matrix();
  Eigen::Matrix4d intrinsics() const;

 private:
  SyntheticOptions options_;
  SourceInfo info_;
  synthetic::RoomScene scene_;  // the one room, or the rooms of a walk
  uint64_t cursor_ = 0;
  std::chrono::steady_clock::time_point start_;
  bool opened_ = false;
};

}  // namespace ep::drivers
