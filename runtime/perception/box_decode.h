// Decoding of one FCAF3D rotated-head candidate into a 9-DoF box (spec 5.3-5.4), in float32 as
// the official code and the PyTorch reference compute it.
//
// Inputs per candidate: the anchor (the voxel's min corner in metres, integer coordinate x 0.01)
// and the 12-vector bbox_pred = (d0..d5, r6[0..5]), where d are the face distances
// (dx_min, dx_max, dy_min, dy_max, dz_min, dz_max) = clamp_min(exp(scale * raw[0:6]), 1e-3) and
// r6 = raw[6:12] is the 6D rotation with y as the primary axis.
// Output: (cx, cy, cz, dx, dy, dz, alpha, beta, gamma), Euler angles intrinsic ZXY.
//
// These are pure functions over plain floats with no state, so they also serve as the CPU
// reference of a device decode.
#pragma once

#include <array>
#include <cstddef>
#include <span>

#include "embodied/core/status.h"

namespace ep::perception {

inline constexpr size_t kBoxDims = 9;        // cx cy cz dx dy dz alpha beta gamma
inline constexpr size_t kBboxPredDims = 12;  // 6 face distances + 6D rotation
inline constexpr float kMinFaceDistance = 1e-3f;
inline constexpr float kOrtho6dEpsilon = 1e-8f;

// Row-major: m[row][col]; the columns of a rotation are the box's local axes in the world.
using Mat3f = std::array<std::array<float, 3>, 3>;
using Vec3f = std::array<float, 3>;

// One face distance from its raw regression output: max(exp(scale * raw), 1e-3); NaN stays NaN
// (torch.clamp propagates it).
float face_distance(float scale, float raw);

// 6D -> rotation, y primary: y = y_raw / (|y_raw| + 1e-8), z = x_raw x y normalised the same
// way, x = y x z; R = [x y z] as columns. Degenerate inputs (zero or parallel vectors) give
// zero columns, as the official code does, never NaN.
Mat3f ortho6d_to_matrix(const Vec3f& x_raw, const Vec3f& y_raw);

// Intrinsic ZXY angles: alpha = atan2(-R01, R11), beta = asin(R21), gamma = atan2(-R20, R22).
Vec3f matrix_to_euler_zxy(const Mat3f& r);

// R = Rz(alpha) Rx(beta) Ry(gamma), right-handed active rotations, multiplied in that order.
Mat3f euler_zxy_to_matrix(const Vec3f& euler_zxy);

// One candidate. The centre is anchor + R_e * s with s = ((d1-d0)/2, (d3-d2)/2, (d5-d4)/2) and
// R_e rebuilt from the Euler angles (not the 6D matrix), as the official
// rotation_3d_in_euler(shift, euler) does; size = (d0+d1, d2+d3, d4+d5).
void decode_box(std::span<const float, 3> anchor, std::span<const float, kBboxPredDims> bbox_pred,
                std::span<float, kBoxDims> box);

// N candidates: anchors [N][3], bbox_preds [N][12] -> boxes [N][9]. kInvalidArgument when the
// sizes disagree.
Status decode_boxes(std::span<const float> anchors, std::span<const float> bbox_preds,
                    std::span<float> boxes);

}  // namespace ep::perception
