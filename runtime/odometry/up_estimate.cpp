#include "embodied/odometry/up_estimate.h"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <numbers>

namespace ep::odometry {
namespace {

double cos_deg(double deg) { return std::cos(deg * std::numbers::pi / 180.0); }
double sin_deg(double deg) { return std::sin(deg * std::numbers::pi / 180.0); }

}  // namespace

Expected<UpEstimator> UpEstimator::create(uint32_t max_width, uint32_t max_height, const UpEstimateOptions& o) {
  if (max_width == 0 || max_height == 0 || o.stride == 0)
    return Status(StatusCode::kInvalidArgument, "up estimate: image capacity and stride must be positive");
  if (!(o.prior_up.norm() > 0) || !o.prior_up.allFinite())
    return Status(StatusCode::kInvalidArgument, "up estimate: the prior up direction must be a non-zero vector");
  if (o.max_horizontal + o.max_vertical > 8)
    return Status(StatusCode::kInvalidArgument, "up estimate: at most 8 planes in all");
  UpEstimator e;
  e.options_ = o;
  e.options_.prior_up = o.prior_up.normalized();
  e.max_width_ = max_width;
  e.max_height_ = max_height;
  const size_t grid = size_t((max_width + o.stride - 1) / o.stride) * ((max_height + o.stride - 1) / o.stride);
  e.points_.reserve(grid);
  e.used_.reserve(grid);
  e.candidates_.reserve(grid);
  e.inliers_.reserve(grid);
  return e;
}

uint32_t UpEstimator::next_random() {
  // xorshift32: deterministic, no state outside this object.
  uint32_t x = rng_;
  x ^= x << 13;
  x ^= x >> 17;
  x ^= x << 5;
  rng_ = x;
  return x;
}

bool UpEstimator::refine(PlaneSummary* plane, uint32_t* count) {
  // Inliers of the current plane, then the least-squares plane through them (smallest
  // eigenvector of their covariance), twice.
  const UpEstimateOptions& o = options_;
  const float cos_normal = float(cos_deg(o.inlier_normal_deg));
  for (int round = 0; round < 2; ++round) {
    inliers_.clear();
    const Eigen::Vector3f m = plane->normal.cast<float>();
    const float off = float(plane->offset);
    for (uint32_t i : candidates_) {
      const GridPoint& g = points_[i];
      const float tol = float(o.inlier_distance_m + o.inlier_depth_fraction * g.p.z());
      if (std::abs(m.dot(g.p) - off) <= tol && std::abs(m.dot(g.n)) >= cos_normal) inliers_.push_back(i);
    }
    if (inliers_.size() < 3) return false;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (uint32_t i : inliers_) mean += points_[i].p.cast<double>();
    mean /= double(inliers_.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (uint32_t i : inliers_) {
      const Eigen::Vector3d d = points_[i].p.cast<double>() - mean;
      cov += d * d.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
    Eigen::Vector3d n = eig.eigenvectors().col(0);
    if (n.dot(plane->normal) < 0) n = -n;
    plane->normal = n;
    plane->offset = n.dot(mean);
  }
  *count = uint32_t(inliers_.size());
  plane->area = 0;
  for (uint32_t i : inliers_) plane->area += double(points_[i].p.z()) * points_[i].p.z();
  plane->area *= pixel_area_;
  return true;
}

template <typename Candidate>
bool UpEstimator::find_plane(Candidate candidate, PlaneSummary* out) {
  const UpEstimateOptions& o = options_;
  candidates_.clear();
  for (uint32_t i = 0; i < points_.size(); ++i)
    if (!used_[i] && candidate(points_[i].n)) candidates_.push_back(i);
  if (candidates_.size() < o.min_plane_points) return false;
  const float cos_normal = float(cos_deg(o.inlier_normal_deg));
  uint32_t best = 0;
  PlaneSummary best_plane;
  const uint32_t n = uint32_t(candidates_.size());
  for (uint32_t it = 0; it < o.ransac_iterations; ++it) {
    const GridPoint& a = points_[candidates_[next_random() % n]];
    const GridPoint& b = points_[candidates_[next_random() % n]];
    const GridPoint& c = points_[candidates_[next_random() % n]];
    Eigen::Vector3f m = (b.p - a.p).cross(c.p - a.p);
    const float len = m.norm();
    if (!(len > 1e-6f)) continue;
    m /= len;
    if (m.dot(a.n) < 0) m = -m;
    // The three points' own normals must agree with the plane's: cheap rejection of triples
    // spread over different surfaces.
    if (m.dot(a.n) < cos_normal || m.dot(b.n) < cos_normal || m.dot(c.n) < cos_normal) continue;
    if (!candidate(m)) continue;
    const float off = m.dot(a.p);
    uint32_t count = 0;
    for (uint32_t i : candidates_) {
      const GridPoint& g = points_[i];
      const float tol = float(o.inlier_distance_m + o.inlier_depth_fraction * g.p.z());
      count += std::abs(m.dot(g.p) - off) <= tol && m.dot(g.n) >= cos_normal;
    }
    if (count > best) {
      best = count;
      best_plane.normal = m.cast<double>();
      best_plane.offset = off;
    }
  }
  if (best < o.min_plane_points) return false;
  uint32_t count = 0;
  if (!refine(&best_plane, &count) || count < o.min_plane_points || !candidate(best_plane.normal.cast<float>()))
    return false;
  for (uint32_t i : inliers_) used_[i] = 1;
  best_plane.inliers = count;
  *out = best_plane;
  return true;
}

Expected<UpEstimate> UpEstimator::estimate(const DepthView& d) {
  EP_RETURN_IF_ERROR(check_depth_view(d, max_width_, max_height_).with_context("up estimate"));
  const UpEstimateOptions& o = options_;
  rng_ = o.seed ? o.seed : 1;
  pixel_area_ = double(o.stride) * o.stride / (d.fx * d.fy);
  points_.clear();
  used_.clear();
  const uint32_t s = o.stride;
  auto depth_at = [&](uint32_t u, uint32_t v) -> float {
    const double z = d.depth[size_t(v) * d.width + u] / d.depth_shift;
    return z >= o.min_depth_m && z <= o.max_depth_m ? float(z) : 0.f;
  };
  auto point = [&](uint32_t u, uint32_t v, float z) {
    return Eigen::Vector3f(float((u - d.cx) / d.fx) * z, float((v - d.cy) / d.fy) * z, z);
  };
  for (uint32_t v = s; v + s < d.height; v += s) {
    for (uint32_t u = s; u + s < d.width; u += s) {
      const float z = depth_at(u, v);
      if (z == 0) continue;
      const float l = depth_at(u - s, v), r = depth_at(u + s, v), t = depth_at(u, v - s), b = depth_at(u, v + s);
      if (l == 0 || r == 0 || t == 0 || b == 0) continue;
      const float jump = 0.05f * z * float(s);  // a depth step, not a slanted surface
      if (std::abs(l - z) > jump || std::abs(r - z) > jump || std::abs(t - z) > jump || std::abs(b - z) > jump) continue;
      const Eigen::Vector3f p = point(u, v, z);
      Eigen::Vector3f n = (point(u, v + s, b) - point(u, v - s, t)).cross(point(u + s, v, r) - point(u - s, v, l));
      const float len = n.norm();
      if (!(len > 0)) continue;
      n /= len;
      if (n.dot(p) > 0) n = -n;  // towards the camera
      points_.push_back({p, n});
    }
  }
  used_.assign(points_.size(), 0);
  UpEstimate out;
  out.points = uint32_t(points_.size());

  const Eigen::Vector3f prior = o.prior_up.cast<float>();
  const float cos_tilt = float(cos_deg(o.max_tilt_deg));
  uint32_t nh = 0;
  PlaneSummary* planes = out.planes;
  while (nh < o.max_horizontal) {
    PlaneSummary p;
    if (!find_plane([&](const Eigen::Vector3f& n) { return n.dot(prior) >= cos_tilt; }, &p)) break;
    planes[nh++] = p;
  }
  if (nh == 0)
    return Status::error(StatusCode::kNotFound,
                         "up estimate: no horizontal plane of %u points within %.0f degrees of image up (%u points with "
                         "normals)",
                         o.min_plane_points, o.max_tilt_deg, out.points);
  // The largest plane leads; planes not parallel to it are left out of the answer.
  auto weight = [&](const PlaneSummary& p) { return o.area_weights ? p.area : double(p.inliers); };
  std::sort(planes, planes + nh, [&](const PlaneSummary& a, const PlaneSummary& b) { return weight(a) > weight(b); });
  // The floor (the lowest horizontal plane) leads when it is large enough: it is the surface most
  // surely level.
  if (o.floor_lead > 0) {
    uint32_t floor = 0;
    for (uint32_t i = 1; i < nh; ++i)
      if (planes[i].offset < planes[floor].offset && weight(planes[i]) >= o.floor_lead * weight(planes[0])) floor = i;
    std::swap(planes[0], planes[floor]);
  }
  const double cos_par = cos_deg(o.parallel_deg);
  uint32_t kept = 0;
  for (uint32_t i = 0; i < nh; ++i)
    if (planes[i].normal.dot(planes[0].normal) >= cos_par) planes[kept++] = planes[i];
  nh = kept;
  Eigen::Vector3d lead = Eigen::Vector3d::Zero();
  for (uint32_t i = 0; i < nh; ++i) lead += weight(planes[i]) * planes[i].normal;
  lead.normalize();

  const Eigen::Vector3f lead_f = lead.cast<float>();
  const float sin_par = float(sin_deg(3 * o.parallel_deg));
  uint32_t nv = 0;
  while (nv < o.max_vertical) {
    PlaneSummary p;
    if (!find_plane([&](const Eigen::Vector3f& n) { return std::abs(n.dot(lead_f)) <= sin_par; }, &p)) break;
    planes[nh + nv++] = p;
  }

  Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
  for (uint32_t i = 0; i < nh; ++i) {
    const Eigen::Vector3d& n = planes[i].normal;
    m += weight(planes[i]) * (Eigen::Matrix3d::Identity() - n * n.transpose());
    out.horizontal_inliers += planes[i].inliers;
  }
  for (uint32_t i = nh; i < nh + nv; ++i) {
    const Eigen::Vector3d& n = planes[i].normal;
    m += o.vertical_weight * weight(planes[i]) * (n * n.transpose());
    out.vertical_inliers += planes[i].inliers;
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(m);
  Eigen::Vector3d up = eig.eigenvectors().col(0);
  if (up.dot(o.prior_up) < 0) up = -up;
  out.up = up.normalized();
  out.horizontal_planes = nh;
  out.vertical_planes = nv;
  return out;
}

}  // namespace ep::odometry
