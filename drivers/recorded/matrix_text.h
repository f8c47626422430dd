// Parsers for the small matrix files of recorded sequences: intrinsics (camera-intrinsics.txt,
// intrinsic.txt, intrinsic_color.txt), 4x4 poses (frame-XXXXXX.pose.txt, pose/N.txt) and
// axis_align_matrix.txt. Numbers are space-, tab- or comma-separated, in any line layout;
// blank and '#' lines are skipped. Every function names `what` in its messages.
#pragma once

#include <Eigen/Core>

#include <string>
#include <string_view>

#include "embodied/core/status.h"

namespace ep::drivers {

// 9 numbers (a row-major 3x3) or 16 (a 4x4) in any line layout. Non-finite values are rejected.
Expected<Eigen::Matrix4d> parse_matrix_text(std::string_view text, const char* what, int* size_out = nullptr);

// Intrinsics: 3x3 K (padded to 4x4) or a 4x4 cam2img. fx, fy > 0, finite, projective row [0 0 1].
Expected<Eigen::Matrix4d> parse_intrinsics_text(std::string_view text, const char* what);
Expected<Eigen::Matrix4d> read_intrinsics_file(const std::string& path);

// A 4x4 matrix exactly (pose or axis alignment); not validated as a rigid transform here.
Expected<Eigen::Matrix4d> parse_matrix4_text(std::string_view text, const char* what);
Expected<Eigen::Matrix4d> read_matrix4_file(const std::string& path);

// A 3-vector on one line (gravity-direction.txt).
Expected<Eigen::Vector3d> read_vector3_file(const std::string& path);

}  // namespace ep::drivers
