#include "embodied/drivers/source_factory.h"

#include <sys/stat.h>

#include <Eigen/Geometry>

#include "embodied/drivers/align/axis_alignment.h"
#include "embodied/drivers/pose/matrix_list_pose_source.h"
#include "embodied/drivers/pose/tum_file_pose_source.h"
#include "embodied/drivers/pose/tum_stream_pose_source.h"
#include "embodied/drivers/recorded/matrix_text.h"
#include "embodied/drivers/recorded/text_numbers.h"
#include "embodied/drivers/source_registry.h"
#include "embodied/drivers/source_uri.h"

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

Expected<std::unique_ptr<FrameSource>> make_frame_source(std::string_view text, const SourceOptions& options) {
  EP_ASSIGN_OR_RETURN(SourceUri u, parse_source_uri(text));
  const SourceScheme* scheme = find_source_scheme(u.scheme);
  if (!scheme) {
    std::string names;
    for (const SourceScheme& sc : source_schemes()) names += (names.empty() ? "" : ", ") + std::string(sc.name);
    return Status::error(StatusCode::kInvalidArgument, "source '%s': unknown scheme '%s' (%s)", u.text.c_str(),
                         u.scheme.c_str(), names.c_str());
  }
  if (!scheme->make) {
    return Status::error(StatusCode::kUnsupported, "%s: this build has no %s driver (its -dev package was missing)",
                         u.text.c_str(), u.scheme.c_str());
  }
  return scheme->make(u, options);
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
