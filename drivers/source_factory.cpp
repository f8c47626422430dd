#include "embodied/drivers/source_factory.h"

#include <sys/stat.h>

#include <Eigen/Geometry>

#include "embodied/drivers/align/axis_alignment.h"
#include "embodied/drivers/pose/matrix_list_pose_source.h"
#include "embodied/drivers/pose/tum_file_pose_source.h"
#include "embodied/drivers/pose/tum_stream_pose_source.h"
#include "embodied/drivers/recorded/layouts.h"
#include "embodied/drivers/recorded/manifest.h"
#include "embodied/drivers/recorded/matrix_text.h"
#include "embodied/drivers/recorded/text_numbers.h"
#include "embodied/drivers/source_uri.h"
#include "embodied/drivers/synthetic/synthetic_source.h"
#if EP_HAVE_V4L2
#include "embodied/drivers/v4l2/v4l2_source.h"
#endif
#if EP_HAVE_OPENNI2
#include "embodied/drivers/openni2/openni2_source.h"
#endif
#if EP_HAVE_LIBCAMERA
#include "embodied/drivers/libcamera/libcamera_source.h"
#endif

namespace ep::drivers {

Expected<AxisAlignOption> parse_axis_align_option(std::string_view text) {
  AxisAlignOption o;
  text = text::trim(text);
  if (text.empty() || text == "source") return o;
  if (text == "identity") {
    o.mode = AxisAlignOption::Mode::kIdentity;
    return o;
  }
  double v[16];
  int count = 0;
  if (text::parse_numbers(text, v, 16, &count) && count == 16) {
    o.mode = AxisAlignOption::Mode::kMatrix;
    for (int i = 0; i < 16; ++i) o.matrix(i / 4, i % 4) = v[i];
    return o;
  }
  EP_ASSIGN_OR_RETURN(o.matrix, read_matrix4_file(std::string(text)));
  o.mode = AxisAlignOption::Mode::kMatrix;
  return o;
}

Expected<AxisAlignOption> parse_up_option(std::string_view text) {
  AxisAlignOption o;
  EP_ASSIGN_OR_RETURN(o.up, parse_up_axis(text));
  o.mode = AxisAlignOption::Mode::kUp;
  return o;
}

namespace {

// URI options every recorded layout accepts: ?axis_align=... and ?up=... override the options.
Status recorded_overrides(const SourceUri& u, AxisAlignOption* align) {
  EP_RETURN_IF_ERROR(u.check_keys({"axis_align", "up"}));
  if (const std::string* a = u.param("axis_align")) {
    EP_ASSIGN_OR_RETURN(*align, parse_axis_align_option(*a));
  }
  if (const std::string* up = u.param("up")) {
    EP_ASSIGN_OR_RETURN(*align, parse_up_option(*up));
  }
  return Status::ok();
}

Expected<std::unique_ptr<FrameSource>> recorded(const SourceUri& u, const SourceOptions& options,
                                                Expected<RecordedSequence> (*describe)(const std::string&)) {
  if (u.path.empty())
    return Status::error(StatusCode::kInvalidArgument, "%s: a path is required (%s:PATH)", u.text.c_str(),
                         u.scheme.c_str());
  AxisAlignOption align = options.axis_align;
  EP_RETURN_IF_ERROR(recorded_overrides(u, &align));
  EP_ASSIGN_OR_RETURN(RecordedSequence seq, describe(u.path));
  return std::unique_ptr<FrameSource>(new RecordedSequenceSource(u.text, std::move(seq), align, options.max_frames));
}

Expected<std::unique_ptr<FrameSource>> synthetic_source(const SourceUri& u, const SourceOptions& options) {
  EP_RETURN_IF_ERROR(u.check_keys({"frames", "width", "height", "live", "fps", "rooms"}));
  SyntheticOptions s;
  EP_ASSIGN_OR_RETURN(long long frames, u.int_param("frames", options.max_frames >= 0 ? options.max_frames : 100, 1,
                                                    1ll << 40));
  EP_ASSIGN_OR_RETURN(long long w, u.int_param("width", 640, 8, 4096));
  EP_ASSIGN_OR_RETURN(long long h, u.int_param("height", 480, 8, 4096));
  EP_ASSIGN_OR_RETURN(s.live, u.bool_param("live", false));
  EP_ASSIGN_OR_RETURN(s.fps, u.double_param("fps", 30.0));
  EP_ASSIGN_OR_RETURN(long long rooms, u.int_param("rooms", 0, 0, 16));
  s.rooms = uint32_t(rooms);
  if (options.max_frames >= 0 && frames > options.max_frames) frames = options.max_frames;
  s.frames = uint64_t(frames);
  s.width = uint32_t(w);
  s.height = uint32_t(h);
  if (options.axis_align.mode != AxisAlignOption::Mode::kFromSource)
    return Status::error(StatusCode::kInvalidArgument, "%s: the synthetic room carries its own axis alignment",
                         u.text.c_str());
  return std::unique_ptr<FrameSource>(new SyntheticSource(u.text, s));
}

Expected<Eigen::Matrix4d> parse_fixed_pose(const SourceUri& u) {
  if (text::trim(u.path).empty()) return Eigen::Matrix4d(Eigen::Matrix4d::Identity());
  double v[16];
  int count = 0;
  if (!text::parse_numbers(u.path, v, 16, &count) || (count != 16 && count != 7))
    return Status::error(StatusCode::kInvalidArgument,
                         "%s: fixed: takes 16 numbers (a row-major 4x4) or 7 (x y z qx qy qz qw)", u.text.c_str());
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  if (count == 16) {
    for (int i = 0; i < 16; ++i) m(i / 4, i % 4) = v[i];
  } else {
    Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
    if (!(q.norm() > 0.9 && q.norm() < 1.1))
      return Status::error(StatusCode::kInvalidArgument, "%s: quaternion norm %.3g is not near 1", u.text.c_str(),
                           q.norm());
    m.topLeftCorner<3, 3>() = q.normalized().toRotationMatrix();
    m.topRightCorner<3, 1>() = Eigen::Vector3d(v[0], v[1], v[2]);
  }
  return m;
}

}  // namespace

// Cameras have no recording to build an alignment from: an explicit matrix (or identity) is
// stamped on every frame they deliver.
class FixedAxisAlign final : public FrameSource {
 public:
  FixedAxisAlign(std::unique_ptr<FrameSource> inner, const Eigen::Matrix4d& a) : inner_(std::move(inner)), a_(a) {}
  Status open(const FrameCapacities& limits) override { return inner_->open(limits); }
  Status next(Frame& frame, std::chrono::milliseconds timeout) override {
    const Status s = inner_->next(frame, timeout);
    if (s.is_ok()) frame.axis_align = a_;
    return s;
  }
  const SourceInfo& info() const override { return inner_->info(); }
  std::span<const float> scene_points() const override { return inner_->scene_points(); }
  void close() override { inner_->close(); }

 private:
  std::unique_ptr<FrameSource> inner_;
  Eigen::Matrix4d a_;
};

Expected<std::unique_ptr<FrameSource>> with_camera_alignment(Expected<std::unique_ptr<FrameSource>> source,
                                                             const SourceUri& u, const AxisAlignOption& align) {
  if (!source.has_value() || align.mode == AxisAlignOption::Mode::kFromSource) return source;
  if (align.mode == AxisAlignOption::Mode::kUp)
    return Status::error(StatusCode::kInvalidArgument,
                         "%s: --up builds an alignment from a recording's poses and depth; give a camera --axis-align",
                         u.text.c_str());
  const Eigen::Matrix4d a = align.mode == AxisAlignOption::Mode::kMatrix ? align.matrix : Eigen::Matrix4d::Identity();
  return std::unique_ptr<FrameSource>(new FixedAxisAlign(std::move(*source), a));
}

Expected<std::unique_ptr<FrameSource>> make_frame_source(std::string_view text, const SourceOptions& options) {
  EP_ASSIGN_OR_RETURN(SourceUri u, parse_source_uri(text));
  if (u.scheme == "frames") return recorded(u, options, describe_frames_dir);
  if (u.scheme == "scannet") return recorded(u, options, describe_scannet_dir);
  if (u.scheme == "tum") return recorded(u, options, describe_tum_dir);
  if (u.scheme == "demo") return recorded(u, options, describe_demo_dir);
  if (u.scheme == "manifest") return recorded(u, options, read_manifest);
  if (u.scheme == "synthetic") return synthetic_source(u, options);
  if (u.scheme == "v4l2" || u.scheme == "openni2" || u.scheme == "libcamera") {
#if EP_HAVE_V4L2
    if (u.scheme == "v4l2") return with_camera_alignment(v4l2::make_v4l2_source(u, options), u, options.axis_align);
#endif
#if EP_HAVE_OPENNI2
    if (u.scheme == "openni2") return with_camera_alignment(make_openni2_source(u, options), u, options.axis_align);
#endif
#if EP_HAVE_LIBCAMERA
    if (u.scheme == "libcamera") return with_camera_alignment(make_libcamera_source(u, options), u, options.axis_align);
#endif
    return Status::error(StatusCode::kUnsupported, "%s: this build has no %s driver (its -dev package was missing)",
                         u.text.c_str(), u.scheme.c_str());
  }
  return Status::error(StatusCode::kInvalidArgument,
                       "source '%s': unknown scheme '%s' (manifest, frames, scannet, tum, demo, v4l2, openni2, "
                       "libcamera, synthetic)",
                       u.text.c_str(), u.scheme.c_str());
}

Expected<std::unique_ptr<PoseSource>> make_pose_source(std::string_view text) {
  EP_ASSIGN_OR_RETURN(SourceUri u, parse_source_uri(text));
  EP_RETURN_IF_ERROR(u.check_keys({"convention", "max_gap"}));
  PoseConvention convention = PoseConvention::kOptical;
  if (const std::string* c = u.param("convention")) {
    if (*c == "body") convention = PoseConvention::kBody;
    else if (*c != "optical")
      return Status::error(StatusCode::kInvalidArgument, "%s: convention must be optical or body", u.text.c_str());
  }
  std::unique_ptr<PoseSource> p;
  if (u.scheme == "tum") {
    if (u.path.empty()) return Status::error(StatusCode::kInvalidArgument, "%s: tum:FILE or tum:- expected", u.text.c_str());
    struct stat st {};
    const bool fifo = u.path != "-" && ::stat(u.path.c_str(), &st) == 0 && S_ISFIFO(st.st_mode);
    EP_ASSIGN_OR_RETURN(double max_gap, u.double_param("max_gap", 0.5));
    if (u.path == "-" || fifo) p.reset(new TumStreamPoseSource(u.path, convention));
    else p.reset(new TumFilePoseSource(u.path, convention, max_gap));
  } else if (u.scheme == "matrices") {
    if (u.path.empty()) return Status::error(StatusCode::kInvalidArgument, "%s: matrices:FILE expected", u.text.c_str());
    p.reset(new MatrixListPoseSource(u.path, convention));
  } else if (u.scheme == "fixed") {
    EP_ASSIGN_OR_RETURN(Eigen::Matrix4d m, parse_fixed_pose(u));
    if (convention == PoseConvention::kBody) m.topLeftCorner<3, 3>() = m.topLeftCorner<3, 3>() * body_to_optical_rotation();
    p.reset(new FixedPoseSource(m));
  } else {
    return Status::error(StatusCode::kInvalidArgument, "poses '%s': unknown scheme '%s' (tum, matrices, fixed)",
                         u.text.c_str(), u.scheme.c_str());
  }
  return p;
}

}  // namespace ep::drivers
