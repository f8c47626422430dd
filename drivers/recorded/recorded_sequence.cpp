#include "embodied/drivers/recorded/recorded_sequence.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cstdio>

#include "embodied/drivers/align/axis_alignment.h"
#include "embodied/core/alloc_stats.h"
#include "embodied/io/npy.h"
#include "embodied/drivers/recorded/matrix_text.h"

namespace ep::drivers {

RecordedSequenceSource::RecordedSequenceSource(std::string uri, RecordedSequence sequence, AxisAlignOption align,
                                               int64_t max_frames)
    : seq_(std::move(sequence)), align_option_(align), max_frames_(max_frames) {
  info_.uri = std::move(uri);
  info_.kind = seq_.kind;
  info_.scene_name = seq_.name;
}

Status RecordedSequenceSource::open(const FrameCapacities& limits) {
  if (seq_.views.empty()) return Status::error(StatusCode::kNotFound, "%s: the sequence has no frames", info_.uri.c_str());
  // --max-frames limits what next() plays, not what the alignment sees (it uses the whole list).
  limit_ = max_frames_ >= 0 && size_t(max_frames_) < seq_.views.size() ? size_t(max_frames_) : seq_.views.size();
  const RecordedView& first = seq_.views.front();
  if (first.colour_path.empty() && first.depth_path.empty())
    return Status::error(StatusCode::kNotFound, "%s: frame 0 has neither colour nor depth", info_.uri.c_str());
  if (!first.colour_path.empty()) {
    EP_ASSIGN_OR_RETURN(ImageShape c, probe_image(first.colour_path));
    info_.colour_width = c.width;
    info_.colour_height = c.height;
  }
  if (!first.depth_path.empty()) {
    EP_ASSIGN_OR_RETURN(ImageShape d, probe_image(first.depth_path));
    if (d.channels != 1 || d.depth_bits != 16)
      return Status::error(StatusCode::kCorruptData, "%s: depth must be one 16-bit channel (%d channel(s), %d bits)",
                           first.depth_path.c_str(), d.channels, d.depth_bits);
    info_.depth_width = d.width;
    info_.depth_height = d.height;
  }
  if (info_.colour_width > limits.colour_width || info_.colour_height > limits.colour_height ||
      info_.depth_width > limits.depth_width || info_.depth_height > limits.depth_height)
    return Status::error(StatusCode::kCapacityExceeded,
                         "%s: frames need colour %ux%u and depth %ux%u; the capacities are %ux%u and %ux%u",
                         info_.uri.c_str(), info_.colour_width, info_.colour_height, info_.depth_width,
                         info_.depth_height, limits.colour_width, limits.colour_height, limits.depth_width,
                         limits.depth_height);
  // One file buffer for the largest image of the sequence.
  size_t largest = 0;
  for (size_t i = 0; i < seq_.views.size(); ++i) {
    for (const std::string* p : {&seq_.views[i].colour_path, &seq_.views[i].depth_path}) {
      if (p->empty()) continue;
      Expected<size_t> n = file_size(*p);
      if (!n.has_value()) return n.status().with_context("%s frame %zu", info_.uri.c_str(), i);
      largest = std::max(largest, *n);
    }
  }
  EP_RETURN_IF_ERROR(file_.reserve(largest + 1));
  EP_RETURN_IF_ERROR(load_points());
  if (info_.max_points > limits.max_points)
    return Status::error(StatusCode::kCapacityExceeded, "%s: a frame carries %u given points; the capacity is %u",
                         info_.uri.c_str(), info_.max_points, limits.max_points);
  info_.frame_count = int64_t(limit_);
  info_.depth_shift = seq_.depth_shift;
  info_.provides_pose = std::any_of(seq_.views.begin(), seq_.views.end(),
                                    [](const RecordedView& v) { return v.has_pose || !v.pose_path.empty(); });
  info_.live = false;
  EP_RETURN_IF_ERROR(choose_axis_align());
  EP_RETURN_IF_ERROR(check_points_frame());
  opened_ = true;
  return Status::ok();
}

Status RecordedSequenceSource::load_points() {
  view_point_offset_.assign(seq_.views.size() + 1, 0);
  for (size_t i = 0; i < seq_.views.size(); ++i) {
    size_t rows = 0;
    if (!seq_.views[i].points_path.empty()) {
      Expected<std::vector<float>> p = io::read_npy_matrix_f32(seq_.views[i].points_path, 3, &rows);
      if (!p.has_value()) return p.status().with_context("%s frame %zu points", info_.uri.c_str(), i);
      view_points_.insert(view_points_.end(), p->begin(), p->end());
      info_.max_points = std::max(info_.max_points, uint32_t(rows));
    }
    view_point_offset_[i + 1] = view_point_offset_[i] + rows;
  }
  if (!seq_.scene_points_path.empty()) {
    size_t rows = 0;
    Expected<std::vector<float>> p = io::read_npy_matrix_f32(seq_.scene_points_path, 3, &rows);
    if (!p.has_value()) return p.status().with_context("%s scene points", info_.uri.c_str());
    scene_points_ = std::move(*p);
  }
  return Status::ok();
}

// Given points are in the recording's own axis-aligned frame (docs/scene-manifest.md): another
// alignment would place the cameras elsewhere than the points.
Status RecordedSequenceSource::check_points_frame() const {
  if (view_points_.empty() && scene_points_.empty()) return Status::ok();
  if (align_option_.mode == AxisAlignOption::Mode::kFromSource) return Status::ok();
  const Eigen::Matrix4d own = seq_.axis_align ? *seq_.axis_align : Eigen::Matrix4d::Identity();
  if ((axis_align_ - own).cwiseAbs().maxCoeff() <= 1e-12) return Status::ok();
  return Status::error(StatusCode::kInvalidArgument,
                       "%s: its given points are in its own axis-aligned frame; another alignment (--axis-align, --up) "
                       "would place the cameras elsewhere",
                       info_.uri.c_str());
}

Status RecordedSequenceSource::choose_axis_align() {
  using Mode = AxisAlignOption::Mode;
  std::optional<Eigen::Vector3d> up;
  switch (align_option_.mode) {
    case Mode::kIdentity: axis_align_ = Eigen::Matrix4d::Identity(); return Status::ok();
    case Mode::kMatrix: axis_align_ = align_option_.matrix; return Status::ok();
    case Mode::kUp: up = align_option_.up; break;
    case Mode::kFromSource:
      if (seq_.axis_align) {
        axis_align_ = *seq_.axis_align;
        return Status::ok();
      }
      if (!seq_.gravity) {
        axis_align_ = Eigen::Matrix4d::Identity();
        return Status::ok();
      }
      up = -*seq_.gravity;
      break;
  }
  // Built by the shared rule (align/axis_alignment.h) from frame 0's pose and the depth of the
  // first frames; start-up only, so allocations are fine here.
  const Eigen::Vector3d gravity = -*up;
  EP_ASSIGN_OR_RETURN(Eigen::Matrix3d r, up_rotation(gravity));
  Eigen::Matrix4d rot4 = Eigen::Matrix4d::Identity();
  rot4.topLeftCorner<3, 3>() = r;
  Frame scratch;
  EP_ASSIGN_OR_RETURN(scratch, Frame::allocate(info_.capacities()));
  std::vector<double> heights;
  Eigen::Matrix4d first_pose = Eigen::Matrix4d::Identity();
  const size_t n = std::min<size_t>(seq_.views.size(), AlignmentRule::kFloorFrames);
  for (size_t i = 0; i < n; ++i) {
    EP_RETURN_IF_ERROR(read_view(i, scratch, /*colour=*/false).with_context("axis alignment"));
    if (!scratch.has_pose())
      return Status::error(StatusCode::kFailedPrecondition, "%s: building a z-up alignment needs the pose of frame %zu: %s",
                           info_.uri.c_str(), i, scratch.pose_status.is_ok() ? "none given" : scratch.pose_status.message());
    if (i == 0) first_pose = scratch.cam2global;
    if (scratch.has_depth())
      append_heights(scratch.depth(), scratch.depth_width, scratch.depth_height, scratch.depth_shift,
                     scratch.depth_cam2img, matmul4_ordered(rot4, scratch.cam2global), &heights);
  }
  axis_align_ = gravity_alignment(r, first_pose, floor_height(heights));
  return Status::ok();
}

Status RecordedSequenceSource::read_view(size_t i, Frame& frame, bool colour) {
  const RecordedView& v = seq_.views[i];
  char what[64];
  std::snprintf(what, sizeof what, "%s frame %zu", seq_.kind.c_str(), i);
  frame.index = i;
  frame.timestamp = v.timestamp;
  frame.has_timestamp = seq_.has_timestamps;
  frame.depth_shift = seq_.depth_shift;
  frame.cam2img = v.cam2img;
  frame.depth_cam2img = v.depth_cam2img;
  frame.axis_align = axis_align_;
  frame.colour_width = frame.colour_height = frame.depth_width = frame.depth_height = 0;
  frame.has_points = false;
  frame.point_count = 0;
  if (colour && !v.colour_path.empty()) {
    EP_RETURN_IF_ERROR(frame.set_colour_size(info_.colour_width, info_.colour_height));
    EP_RETURN_IF_ERROR(file_.read(v.colour_path));
    EP_RETURN_IF_ERROR(decode_colour(file_.bytes(), frame.colour(), info_.colour_width, info_.colour_height, what)
                           .with_context("%s", v.colour_path.c_str()));
  }
  if (!v.depth_path.empty()) {
    EP_RETURN_IF_ERROR(frame.set_depth_size(info_.depth_width, info_.depth_height));
    EP_RETURN_IF_ERROR(file_.read(v.depth_path));
    EP_RETURN_IF_ERROR(decode_depth16(file_.bytes(), frame.depth(), info_.depth_width, info_.depth_height, what)
                           .with_context("%s", v.depth_path.c_str()));
    if (seq_.invalid_depth) {
      uint16_t* d = frame.depth();
      const size_t n = size_t(info_.depth_width) * info_.depth_height;
      for (size_t k = 0; k < n; ++k)
        if (d[k] == seq_.invalid_depth) d[k] = 0;
    }
  }
  if (!v.pose_error.empty()) {
    frame.clear_pose();
    frame.pose = PoseState::kRejected;
    frame.pose_status = Status(StatusCode::kInvalidArgument, v.pose_error);
  } else if (!v.pose_path.empty()) {
    // Per-frame pose files are read here; a bad one rejects this frame's pose only.
    Status s = file_.read(v.pose_path);
    Expected<Eigen::Matrix4d> m = s.is_ok() ? parse_matrix4_text(std::string_view(reinterpret_cast<const char*>(
                                                  file_.bytes().data()), file_.bytes().size()), what)
                                            : Expected<Eigen::Matrix4d>(s);
    if (m.has_value()) {
      frame.set_pose(*m, PoseState::kMeasured);
    } else {
      frame.clear_pose();
      frame.pose = PoseState::kRejected;
      frame.pose_status = m.status().with_context("%s", v.pose_path.c_str());
    }
  } else if (v.has_pose) {
    frame.set_pose(v.cam2global, PoseState::kMeasured);
  } else {
    frame.clear_pose();
  }
  const size_t rows = view_point_offset_[i + 1] - view_point_offset_[i];
  if (!v.points_path.empty()) {
    EP_RETURN_IF_ERROR(frame.set_point_count(uint32_t(rows)));
    std::copy_n(view_points_.data() + view_point_offset_[i] * 3, rows * 3, frame.points().data());
    frame.has_points = true;
  }
  return Status::ok();
}

Status RecordedSequenceSource::next(Frame& frame, std::chrono::milliseconds) {
  if (!opened_) return Status::error(StatusCode::kFailedPrecondition, "%s: next() before open()", info_.uri.c_str());
  if (cursor_ >= limit_)
    return Status::error(StatusCode::kUnavailable, "%s: end of the sequence after %zu frames", info_.uri.c_str(), limit_);
  const size_t i = cursor_++;
  return read_view(i, frame);
}

}  // namespace ep::drivers
