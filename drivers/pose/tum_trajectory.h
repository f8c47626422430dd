// TUM RGB-D trajectories: lines "timestamp tx ty tz qx qy qz qw" (metres; quaternion scalar
// last, as scipy and the TUM benchmark write it), '#' comments. Parsing and interpolation.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <span>
#include <string_view>
#include <vector>

#include "embodied/core/status.h"

namespace ep::drivers {

struct TumPose {
  double timestamp = 0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();  // normalised
};

// One line. `what` and `line_number` name it in messages. A quaternion whose norm is far
// from 1 (outside [0.9, 1.1]) or zero is rejected; others are normalised.
Status parse_tum_line(std::string_view line, const char* what, size_t line_number, TumPose* out,
                      std::string_view* timestamp_token = nullptr);

struct TumParseOptions {
  bool skip_first_line = false;  // the EmbodiedScan demo's poses.txt starts with a header
  bool require_increasing = true;
};
Expected<std::vector<TumPose>> parse_tum_trajectory(std::string_view text, const char* what,
                                                    const TumParseOptions& options = {});

// Camera-to-world at time t: linear in position, slerp in rotation between the two bracketing
// samples. Times outside [first - tolerance, last + tolerance] give kNotFound; a gap between
// bracketing samples wider than max_gap_s (when > 0) also gives kNotFound.
Expected<Eigen::Matrix4d> interpolate_tum(const std::vector<TumPose>& trajectory, double t,
                                          double tolerance_s = 1e-6, double max_gap_s = 0);

Eigen::Matrix4d tum_to_matrix(const TumPose& p);

// "timestamp tx ty tz qx qy qz qw\n" for a camera-to-world pose (quaternion with qw >= 0),
// into `out` with a NUL after it; the length, or 0 when it does not fit. No heap.
size_t format_tum_line(double timestamp, const Eigen::Matrix4d& cam2world, std::span<char> out);
TumPose interpolate_pair(const TumPose& a, const TumPose& b, double t);

}  // namespace ep::drivers
