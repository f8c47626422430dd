// The 9-DoF oriented box of EmbodiedScan: centre, full extents along the box's own axes, and
// intrinsic ZXY Euler angles (alpha about z, beta about x, gamma about y), in the axis-aligned
// world frame. R = Rz(alpha) Rx(beta) Ry(gamma) with right-handed elementary rotations; the
// corners are c + R (size * (b - 0.5)) for b in {0,1}^3.
#pragma once

#include <array>

#include "embodied/core/status.h"

namespace ep::eval {

using Vec3 = std::array<double, 3>;
using Mat3 = std::array<Vec3, 3>;  // row-major: m[row][col]

struct Box9 {
  Vec3 center{};
  Vec3 size{};
  Vec3 euler_zxy{};  // radians
};

Mat3 rotation_zxy(const Vec3& euler_zxy);

// The 8 corners in the official order (x, y, z bits): 000, 001, 011, 010, 100, 101, 111, 110.
std::array<Vec3, 8> box_corners(const Box9& box);

double box_volume(const Box9& box);

// kInvalidArgument unless every value is finite and every size >= 0; `what` names the box.
Status check_box(const Box9& box, const char* what);

}  // namespace ep::eval
