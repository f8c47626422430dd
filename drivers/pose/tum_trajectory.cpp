#include "embodied/drivers/pose/tum_trajectory.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "embodied/drivers/recorded/text_numbers.h"

namespace ep::drivers {

Status parse_tum_line(std::string_view line, const char* what, size_t line_number, TumPose* out,
                      std::string_view* timestamp_token) {
  text::FieldReader fields(line);
  std::string_view f[9];
  int n = 0;
  std::string_view tok;
  while (fields.next(&tok)) {
    if (n < 9) f[n] = tok;
    ++n;
  }
  if (n != 8)
    return Status::error(StatusCode::kCorruptData, "%s: line %zu has %d fields; 'timestamp tx ty tz qx qy qz qw' expected",
                         what, line_number, n);
  double v[8];
  for (int i = 0; i < 8; ++i) {
    if (!text::parse_double(f[i], &v[i]) || !std::isfinite(v[i]))
      return Status::error(StatusCode::kCorruptData, "%s: line %zu field %d is not a finite number", what, line_number,
                           i + 1);
  }
  const double norm = std::sqrt(v[4] * v[4] + v[5] * v[5] + v[6] * v[6] + v[7] * v[7]);
  if (!(norm > 0.9 && norm < 1.1))
    return Status::error(StatusCode::kCorruptData, "%s: line %zu: quaternion norm %.4g is not near 1", what,
                         line_number, norm);
  out->timestamp = v[0];
  out->position = Eigen::Vector3d(v[1], v[2], v[3]);
  out->rotation = Eigen::Quaterniond(v[7] / norm, v[4] / norm, v[5] / norm, v[6] / norm);  // w, x, y, z
  if (timestamp_token) *timestamp_token = f[0];
  return Status::ok();
}

Expected<std::vector<TumPose>> parse_tum_trajectory(std::string_view text, const char* what,
                                                    const TumParseOptions& options) {
  std::vector<TumPose> poses;
  text::LineReader lines(text);
  std::string_view line;
  bool first = true;
  while (lines.next(&line)) {
    if (first && options.skip_first_line) {
      first = false;
      continue;
    }
    first = false;
    if (text::is_blank_or_comment(line)) continue;
    TumPose p;
    EP_RETURN_IF_ERROR(parse_tum_line(line, what, lines.line_number(), &p));
    if (options.require_increasing && !poses.empty() && !(p.timestamp > poses.back().timestamp))
      return Status::error(StatusCode::kCorruptData, "%s: line %zu: timestamp %.6f does not increase (previous %.6f)",
                           what, lines.line_number(), p.timestamp, poses.back().timestamp);
    poses.push_back(p);
  }
  if (poses.empty()) return Status::error(StatusCode::kCorruptData, "%s: no poses", what);
  return poses;
}

Eigen::Matrix4d tum_to_matrix(const TumPose& p) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = p.rotation.toRotationMatrix();
  m.topRightCorner<3, 1>() = p.position;
  return m;
}

size_t format_tum_line(double timestamp, const Eigen::Matrix4d& m, std::span<char> out) {
  Eigen::Quaterniond q(Eigen::Matrix3d(m.topLeftCorner<3, 3>()));
  q.normalize();
  if (q.w() < 0) q.coeffs() *= -1;  // the same rotation; one sign for every line
  const int n = std::snprintf(out.data(), out.size(), "%.6f %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n", timestamp, m(0, 3),
                              m(1, 3), m(2, 3), q.x(), q.y(), q.z(), q.w());
  return n > 0 && size_t(n) < out.size() ? size_t(n) : 0;
}

TumPose interpolate_pair(const TumPose& a, const TumPose& b, double t) {
  const double span = b.timestamp - a.timestamp;
  double w = span > 0 ? (t - a.timestamp) / span : 0.0;
  w = std::clamp(w, 0.0, 1.0);
  TumPose r;
  r.timestamp = t;
  r.position = (1 - w) * a.position + w * b.position;
  r.rotation = a.rotation.slerp(w, b.rotation).normalized();  // Eigen's slerp takes the short arc
  return r;
}

Expected<Eigen::Matrix4d> interpolate_tum(const std::vector<TumPose>& traj, double t, double tolerance_s,
                                          double max_gap_s) {
  if (traj.empty()) return Status::error(StatusCode::kNotFound, "empty trajectory");
  if (t < traj.front().timestamp - tolerance_s || t > traj.back().timestamp + tolerance_s)
    return Status::error(StatusCode::kNotFound, "time %.6f is outside the trajectory [%.6f, %.6f]", t,
                         traj.front().timestamp, traj.back().timestamp);
  auto it = std::lower_bound(traj.begin(), traj.end(), t,
                             [](const TumPose& p, double v) { return p.timestamp < v; });
  if (it == traj.end()) return tum_to_matrix(traj.back());
  if (it == traj.begin() || it->timestamp == t) return tum_to_matrix(*it);
  const TumPose& a = *(it - 1);
  const TumPose& b = *it;
  if (max_gap_s > 0 && b.timestamp - a.timestamp > max_gap_s)
    return Status::error(StatusCode::kNotFound, "time %.6f falls in a %.3f s gap of the trajectory", t,
                         b.timestamp - a.timestamp);
  return tum_to_matrix(interpolate_pair(a, b, t));
}

}  // namespace ep::drivers
