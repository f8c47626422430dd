// A recorded RGB-D sequence described as a list of views, whatever its on-disk layout
// (frames:, scannet:, tum:, demo:, manifest:), and the one source that plays any of them.
#pragma once

#include <Eigen/Core>

#include <optional>
#include <string>
#include <vector>

#include "embodied/drivers/frame_source.h"
#include "embodied/drivers/recorded/image_decode.h"

namespace ep::drivers {

struct RecordedView {
  std::string colour_path;  // empty: no colour
  std::string depth_path;   // empty: no depth
  Eigen::Matrix4d cam2img = Eigen::Matrix4d::Identity();
  Eigen::Matrix4d depth_cam2img = Eigen::Matrix4d::Identity();
  std::string pose_path;    // a 4x4 camera-to-world text file, read per frame; or
  Eigen::Matrix4d cam2global = Eigen::Matrix4d::Identity();
  bool has_pose = false;    // cam2global is given (already in OpenCV camera axes)
  std::string pose_error;   // a pose that could not be read at open (reported on its frame)
  double timestamp = 0;
  std::string points_path;  // N x 3 float32 .npy, axis-aligned (manifest views[i].points)
};

// How the axis-align matrix is chosen (explicit options of the source URI / command line).
struct AxisAlignOption {
  enum class Mode : uint8_t {
    kFromSource,  // the recording's own matrix, or one built from its gravity vector; else identity
    kIdentity,
    kMatrix,      // `matrix` below
    kUp,          // built from `up` (raw-world up direction) by the AlignmentRule
  };
  Mode mode = Mode::kFromSource;
  Eigen::Matrix4d matrix = Eigen::Matrix4d::Identity();
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
};

struct RecordedSequence {
  std::string kind;  // "frames", "scannet", "tum", "demo", "manifest"
  std::string name;
  std::vector<RecordedView> views;
  float depth_shift = 1000.f;
  uint16_t invalid_depth = 0;  // a raw value that means "no measurement" besides 0 (7-Scenes: 65535)
  std::optional<Eigen::Matrix4d> axis_align;  // given by the recording
  std::optional<Eigen::Vector3d> gravity;     // raw-world gravity direction (points down)
  std::string scene_points_path;              // manifest "points"
  bool has_timestamps = true;                 // false: timestamps are nominal (index / 30 Hz)
};

class RecordedSequenceSource final : public FrameSource {
 public:
  RecordedSequenceSource(std::string uri, RecordedSequence sequence, AxisAlignOption align, int64_t max_frames);
  Status open(const FrameCapacities& limits) override;
  Status next(Frame& frame, std::chrono::milliseconds timeout) override;
  const SourceInfo& info() const override { return info_; }
  std::span<const float> scene_points() const override { return scene_points_; }
  const RecordedSequence& sequence() const { return seq_; }
  const Eigen::Matrix4d& axis_align() const { return axis_align_; }

 private:
  Status choose_axis_align();
  Status load_points();
  Status check_points_frame() const;
  Status read_view(size_t i, Frame& frame, bool colour = true);

  RecordedSequence seq_;
  AxisAlignOption align_option_;
  int64_t max_frames_;
  SourceInfo info_;
  Eigen::Matrix4d axis_align_ = Eigen::Matrix4d::Identity();
  FileBuffer file_;
  std::vector<float> view_points_;        // all views' given points, concatenated
  std::vector<size_t> view_point_offset_; // rows; size views + 1
  std::vector<float> scene_points_;
  size_t cursor_ = 0;
  size_t limit_ = 0;  // frames next() delivers (max_frames)
  bool opened_ = false;
};

}  // namespace ep::drivers
