// The up direction (against gravity) in a camera's frame, from one depth image: the floor and
// the other dominant horizontal planes (table tops, counters), with the walls as a check.
//
//   1. Points and normals on a grid of every `stride`-th pixel (central differences `stride`
//      pixels apart; none across depth jumps).
//   2. RANSAC (a fixed-seed generator: the same image gives the same answer) for up to
//      max_horizontal planes among the points whose normal is within max_tilt_deg of the prior
//      up (the camera held roughly upright: image up, -y); each plane refined by least squares
//      on its inliers (distance within inlier_distance_m + inlier_depth_fraction * depth, normal
//      within inlier_normal_deg). A plane's weight is the area its points cover (near surfaces
//      are sampled densely, so counts would favour them). The floor (the lowest plane, when at
//      least floor_lead of the largest's weight) leads, else the largest; planes not parallel
//      to the lead within parallel_deg are dropped: a table a degree out of level, two table
//      tops merged into one tilted plane, a slope.
//   3. Up to max_vertical planes perpendicular (within 3 x parallel_deg) to that direction.
//   4. up = the unit vector u minimising sum_h w_h |u x m_h|^2 + vertical_weight sum_v w_v
//      (u . m_v)^2 over the horizontal normals m_h and vertical normals m_v (the smallest
//      eigenvector), turned towards the prior. The walls are reported but do not vote by
//      default: in real depth they lean a degree or two where floors stay level (7-Scenes).
// kNotFound when no horizontal plane reaches min_plane_points. Allocates only at create().
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/odometry/depth_view.h"

namespace ep::odometry {

struct UpEstimateOptions {
  uint32_t stride = 4;
  double min_depth_m = 0.2, max_depth_m = 6.0;
  Eigen::Vector3d prior_up = Eigen::Vector3d(0, -1, 0);  // camera axes: image up
  double max_tilt_deg = 60;
  uint32_t max_horizontal = 4, max_vertical = 4;
  uint32_t ransac_iterations = 300;
  double inlier_distance_m = 0.015, inlier_depth_fraction = 0.01;
  double inlier_normal_deg = 20;
  double parallel_deg = 1;
  bool area_weights = true;     // weigh planes by the area their points cover, not their count
  double vertical_weight = 0;   // the walls' weight against the horizontal planes'
  double floor_lead = 0.25;     // the lowest plane leads at this fraction of the largest's weight (0: the largest)
  uint32_t min_plane_points = 200;  // grid points
  uint32_t seed = 1;
};

struct PlaneSummary {
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // unit; towards the prior up for horizontal planes
  double offset = 0;                                 // normal . p = offset on the plane (metres)
  uint32_t inliers = 0;
  double area = 0;  // sum over the inliers of depth^2 / (fx fy) * stride^2: square metres
};

struct UpEstimate {
  Eigen::Vector3d up = Eigen::Vector3d::Zero();  // unit, camera axes
  uint32_t points = 0;                            // grid points with a normal
  uint32_t horizontal_planes = 0, horizontal_inliers = 0;
  uint32_t vertical_planes = 0, vertical_inliers = 0;
  PlaneSummary planes[8];                         // horizontal first, then vertical
};

class UpEstimator {
 public:
  static Expected<UpEstimator> create(uint32_t max_width, uint32_t max_height, const UpEstimateOptions& options = {});
  Expected<UpEstimate> estimate(const DepthView& depth);
  const UpEstimateOptions& options() const { return options_; }

 private:
  struct GridPoint {
    Eigen::Vector3f p, n;
  };
  uint32_t next_random();
  // RANSAC for one plane among the unused points passing `candidate`; then refined.
  template <typename Candidate>
  bool find_plane(Candidate candidate, PlaneSummary* out);
  bool refine(PlaneSummary* plane, uint32_t* count);

  UpEstimateOptions options_;
  uint32_t max_width_ = 0, max_height_ = 0;
  std::vector<GridPoint> points_;
  std::vector<uint8_t> used_;
  std::vector<uint32_t> candidates_;
  std::vector<uint32_t> inliers_;
  uint32_t rng_ = 1;
  double pixel_area_ = 0;
};

}  // namespace ep::odometry
