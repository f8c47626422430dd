// Camera geometry shared by the pipelines, computed the way the official code does it:
// the model extrinsic E = inv(A T) in float64, cast to float32; the projection P = K_c E in
// float32; pose checks (finite, rigid within tolerance).
#pragma once

#include <array>

#include "embodied/core/status.h"

namespace ep::perception {

using Mat4d = std::array<double, 16>;  // row-major
using Mat4f = std::array<float, 16>;

Mat4d multiply(const Mat4d& a, const Mat4d& b);
Expected<Mat4d> invert(const Mat4d& m);

// float32(K) @ float32(inv(A T)), as EmbodiedScan's projection of world points into the image.
Expected<Mat4f> projection_matrix(const Mat4d& cam2img, const Mat4d& axis_align, const Mat4d& cam2global);

// A camera-to-world pose must be finite, its rotation orthonormal (R R^T = I within `tol`) with
// det +1, and its last row (0, 0, 0, 1).
Status check_rigid(const Mat4d& pose, double tol, const char* what);

}  // namespace ep::perception
