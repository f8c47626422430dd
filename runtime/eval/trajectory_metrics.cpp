#include "embodied/eval/trajectory_metrics.h"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <numbers>

namespace ep::eval {
namespace {

double median_of(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double rms_of(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return v.empty() ? 0 : std::sqrt(s / double(v.size()));
}

bool finite(const Eigen::Matrix4d& m) { return m.allFinite(); }

}  // namespace

std::vector<std::pair<size_t, size_t>> match_by_timestamp(std::span<const TimedPose> gt,
                                                          std::span<const TimedPose> est, double max_diff_s) {
  std::vector<std::pair<size_t, size_t>> out;
  std::vector<bool> used(gt.size(), false);
  for (size_t e = 0; e < est.size(); ++e) {
    const double t = est[e].timestamp;
    const auto it = std::lower_bound(gt.begin(), gt.end(), t,
                                     [](const TimedPose& p, double x) { return p.timestamp < x; });
    size_t best = gt.size();
    double best_diff = max_diff_s;
    for (auto c : {it - 1, it}) {  // the neighbours in time
      if (c < gt.begin() || c >= gt.end()) continue;
      const size_t i = size_t(c - gt.begin());
      const double diff = std::abs(gt[i].timestamp - t);
      if (!used[i] && diff <= best_diff) best = i, best_diff = diff;
    }
    if (best == gt.size()) continue;
    used[best] = true;
    out.push_back({best, e});
  }
  return out;
}

Expected<RigidAlignment> align_rigid(std::span<const Eigen::Vector3d> gt, std::span<const Eigen::Vector3d> est) {
  if (gt.size() != est.size())
    return Status::error(StatusCode::kInvalidArgument, "alignment: %zu ground-truth and %zu estimated positions",
                         gt.size(), est.size());
  if (gt.empty()) return Status(StatusCode::kInvalidArgument, "alignment: no positions");
  Eigen::Vector3d mg = Eigen::Vector3d::Zero(), me = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < gt.size(); ++i) {
    if (!gt[i].allFinite() || !est[i].allFinite())
      return Status::error(StatusCode::kInvalidArgument, "alignment: position %zu is not finite", i);
    mg += gt[i];
    me += est[i];
  }
  mg /= double(gt.size());
  me /= double(gt.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < gt.size(); ++i) cov += (gt[i] - mg) * (est[i] - me).transpose();
  // Umeyama: R = U S V^T with S = diag(1, 1, det(U V^T)) so that R is a rotation, not a reflection.
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d s = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) s(2, 2) = -1;
  RigidAlignment a;
  a.rotation = svd.matrixU() * s * svd.matrixV().transpose();
  a.translation = mg - a.rotation * me;
  return a;
}

Expected<AteResult> absolute_trajectory_error(std::span<const Eigen::Matrix4d> gt, std::span<const Eigen::Matrix4d> est) {
  if (gt.size() != est.size())
    return Status::error(StatusCode::kInvalidArgument, "ATE: %zu ground-truth and %zu estimated poses", gt.size(),
                         est.size());
  std::vector<Eigen::Vector3d> pg(gt.size()), pe(est.size());
  for (size_t i = 0; i < gt.size(); ++i) {
    pg[i] = gt[i].topRightCorner<3, 1>();
    pe[i] = est[i].topRightCorner<3, 1>();
  }
  EP_ASSIGN_OR_RETURN(RigidAlignment a, align_rigid(pg, pe));
  AteResult r;
  r.poses = gt.size();
  r.alignment = a;
  std::vector<double> d(gt.size());
  for (size_t i = 0; i < gt.size(); ++i) d[i] = (a.rotation * pe[i] + a.translation - pg[i]).norm();
  r.rmse_m = rms_of(d);
  double sum = 0;
  for (double x : d) sum += x, r.max_m = std::max(r.max_m, x);
  r.mean_m = sum / double(d.size());
  r.median_m = median_of(d);
  return r;
}

double rotation_angle_deg(const Eigen::Matrix3d& r) {
  const double c = std::clamp((r.trace() - 1.0) / 2.0, -1.0, 1.0);
  return std::acos(c) * 180.0 / std::numbers::pi;
}

Expected<RpeResult> relative_pose_error(std::span<const Eigen::Matrix4d> gt, std::span<const Eigen::Matrix4d> est) {
  if (gt.size() != est.size())
    return Status::error(StatusCode::kInvalidArgument, "RPE: %zu ground-truth and %zu estimated poses", gt.size(),
                         est.size());
  if (gt.size() < 2) return Status(StatusCode::kInvalidArgument, "RPE: fewer than two poses");
  RpeResult r;
  for (size_t i = 0; i + 1 < gt.size(); ++i) {
    if (!finite(gt[i]) || !finite(est[i]) || !finite(gt[i + 1]) || !finite(est[i + 1]))
      return Status::error(StatusCode::kInvalidArgument, "RPE: pose %zu or %zu is not finite", i, i + 1);
    const Eigen::Matrix4d dg = gt[i].inverse() * gt[i + 1];
    const Eigen::Matrix4d de = est[i].inverse() * est[i + 1];
    const Eigen::Matrix4d e = dg.inverse() * de;
    r.translation_m.push_back(e.topRightCorner<3, 1>().norm());
    r.rotation_deg.push_back(rotation_angle_deg(e.topLeftCorner<3, 3>()));
  }
  r.pairs = r.translation_m.size();
  r.median_translation_m = median_of(r.translation_m);
  r.median_rotation_deg = median_of(r.rotation_deg);
  r.rmse_translation_m = rms_of(r.translation_m);
  r.rmse_rotation_deg = rms_of(r.rotation_deg);
  r.max_translation_m = *std::max_element(r.translation_m.begin(), r.translation_m.end());
  r.max_rotation_deg = *std::max_element(r.rotation_deg.begin(), r.rotation_deg.end());
  return r;
}

Expected<double> angle_between_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double na = a.norm(), nb = b.norm();
  if (!std::isfinite(na) || !std::isfinite(nb) || na == 0 || nb == 0)
    return Status(StatusCode::kInvalidArgument, "angle between directions: a zero or non-finite vector");
  // atan2 of |a x b| and a . b: accurate for small angles, where acos of the dot is not.
  return std::atan2(a.cross(b).norm(), a.dot(b)) * 180.0 / std::numbers::pi;
}

}  // namespace ep::eval
