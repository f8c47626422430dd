#include "embodied/drivers/source_registry.h"

#include <Eigen/Core>

#include "embodied/drivers/recorded/layouts.h"
#include "embodied/drivers/recorded/manifest.h"
#include "embodied/drivers/source_factory.h"
#include "embodied/drivers/synthetic/synthetic_source.h"
#include "embodied/drivers/plugin/plugin_loader.h"
#if EP_HAVE_V4L2
#include "embodied/drivers/v4l2/v4l2_source.h"
#endif

// The drivers this build has (ep_drivers defines each one it found as 1).
#ifndef EP_HAVE_OPENNI2
#define EP_HAVE_OPENNI2 0
#endif
#ifndef EP_HAVE_LIBCAMERA
#define EP_HAVE_LIBCAMERA 0
#endif

namespace ep::drivers {
namespace {

using SourcePtr = Expected<std::unique_ptr<FrameSource>>;

// --- recordings and the synthetic room -------------------------------------------------------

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

template <Expected<RecordedSequence> (*describe)(const std::string&)>
SourcePtr recorded(const SourceUri& u, const SourceOptions& options) {
  if (u.path.empty())
    return Status::error(StatusCode::kInvalidArgument, "%s: a path is required (%s:PATH)", u.text.c_str(),
                         u.scheme.c_str());
  AxisAlignOption align = options.axis_align;
  EP_RETURN_IF_ERROR(recorded_overrides(u, &align));
  EP_ASSIGN_OR_RETURN(RecordedSequence seq, describe(u.path));
  return std::unique_ptr<FrameSource>(new RecordedSequenceSource(u.text, std::move(seq), align, options.max_frames));
}

SourcePtr synthetic_source(const SourceUri& u, const SourceOptions& options) {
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

// --- cameras ---------------------------------------------------------------------------------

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

// A camera driver's source with the --axis-align it was given.
template <SourcePtr (*make)(const SourceUri&, const SourceOptions&)>
SourcePtr camera(const SourceUri& u, const SourceOptions& options) {
  SourcePtr source = make(u, options);
  const AxisAlignOption& align = options.axis_align;
  if (!source.has_value() || align.mode == AxisAlignOption::Mode::kFromSource) return source;
  if (align.mode == AxisAlignOption::Mode::kUp)
    return Status::error(StatusCode::kInvalidArgument,
                         "%s: --up builds an alignment from a recording's poses and depth; give a camera --axis-align",
                         u.text.c_str());
  const Eigen::Matrix4d a = align.mode == AxisAlignOption::Mode::kMatrix ? align.matrix : Eigen::Matrix4d::Identity();
  return std::unique_ptr<FrameSource>(new FixedAxisAlign(std::move(*source), a));
}

// A camera scheme's driver: null where this build lacks it.
struct CameraDriver {
  SourcePtr (*make)(const SourceUri&, const SourceOptions&) = nullptr;
  Expected<CameraList> (*list)() = nullptr;
};

#if EP_HAVE_V4L2
Expected<CameraList> list_v4l2() {
  CameraList l;
  for (const auto& n : v4l2::list_v4l2_nodes()) {
    l.cameras.push_back({"v4l2:" + n.path, n.card + " (" + n.driver + ") formats " + n.formats});
  }
  l.when_none = "none (no /dev/video* capture node)";
  return l;
}
constexpr CameraDriver kV4l2{camera<v4l2::make_v4l2_source>, list_v4l2};
#else
constexpr CameraDriver kV4l2{};
#endif

// OpenNI2 and libcamera are modules loaded when their scheme is first used (plugin/): the
// binary starts on a robot without their libraries.
template <const char* kScheme>
SourcePtr make_from_plugin(const SourceUri& u, const SourceOptions& options) {
  EP_ASSIGN_OR_RETURN(const CameraPlugin* p, load_camera_plugin(kScheme));
  return p->make(u, options);
}
template <const char* kScheme>
Expected<CameraList> list_from_plugin() {
  EP_ASSIGN_OR_RETURN(const CameraPlugin* p, load_camera_plugin(kScheme));
  if (!p->list) return Status::error(StatusCode::kUnsupported, "%s: the driver cannot list its cameras", kScheme);
  return p->list();
}
template <const char* kScheme, bool kBuilt>
constexpr CameraDriver plugin_driver() {
  if constexpr (kBuilt) return {camera<make_from_plugin<kScheme>>, list_from_plugin<kScheme>};
  return {};
}
constexpr char kOpenNi2[] = "openni2";
constexpr char kLibcamera[] = "libcamera";

// A camera row: `title` heads its list in `embodied devices`, `package` is what a build
// without the driver lacked.
constexpr SourceScheme camera_scheme(const char* name, const char* usage, const char* what, CameraDriver driver,
                                     const char* title, const char* package) {
  return {name, SourceKind::kCamera, usage, what, driver.make, title, package, driver.list};
}

const SourceScheme kSchemes[] = {
    {"manifest", SourceKind::kRecording, "manifest:PATH", "a scene manifest (docs/scene-manifest.md)", recorded<read_manifest>},
    {"frames", SourceKind::kRecording, "frames:DIR", "7-Scenes / 3DMatch frames", recorded<describe_frames_dir>},
    {"scannet", SourceKind::kRecording, "scannet:DIR", "a ScanNet export", recorded<describe_scannet_dir>},
    {"tum", SourceKind::kRecording, "tum:DIR", "a TUM RGB-D sequence", recorded<describe_tum_dir>},
    {"demo", SourceKind::kRecording, "demo:DIR", "EmbodiedScan's demo layout", recorded<describe_demo_dir>},
    camera_scheme("v4l2", "v4l2:/dev/videoN[?depth=...]", "a V4L2 camera", kV4l2, "V4L2 capture nodes", "libv4l-dev"),
    camera_scheme(kOpenNi2, "openni2:[URI]", "an OpenNI2 depth camera", plugin_driver<kOpenNi2, EP_HAVE_OPENNI2>(),
                  "OpenNI2 devices", "libopenni2-dev"),
    camera_scheme(kLibcamera, "libcamera:ID", "a libcamera camera", plugin_driver<kLibcamera, EP_HAVE_LIBCAMERA>(),
                  "libcamera cameras", "libcamera-dev"),
    {"synthetic", SourceKind::kGenerated, "synthetic:[?frames=N&rooms=K]", "a rendered room, or a walk through K rooms", synthetic_source},
};

}  // namespace

std::span<const SourceScheme> source_schemes() { return kSchemes; }

const SourceScheme* find_source_scheme(std::string_view name) {
  for (const SourceScheme& s : kSchemes) {
    if (name == s.name) return &s;
  }
  return nullptr;
}

std::string source_usages(SourceKind kind) {
  std::string out;
  for (const SourceScheme& s : kSchemes) {
    if (s.kind == kind) out += (out.empty() ? "" : ", ") + std::string(s.usage);
  }
  return out;
}

}  // namespace ep::drivers
