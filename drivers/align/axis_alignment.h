// Axis alignment: the matrix A (raw world -> axis-aligned world) the models expect: z up,
// gravity-aligned, floor at z = 0, x/y centred on the first camera.
//
// When a recording gives no A (frames: with gravity-direction.txt, or an explicit --up), one is
// built by the rule the PyTorch reference also implements (tools/reference/NOTES.md section
// 1.2), bit for bit in float64 with a fixed operation order:
//   R = the smallest rotation taking up = -g/|g| to +z (Rodrigues), Rot4 = [R 0; 0 1];
//   tx, ty = -(Rot4 T_0) translation x, y (T_0: the first frame's camera-to-world);
//   tz = -(the 1st-percentile, lower order statistic, of the aligned heights of every valid
//   depth pixel of the first kFloorFrames frames), 0 when there are none.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <string_view>
#include <vector>

#include "embodied/core/status.h"

namespace ep::drivers {

// Constants of the built alignment, shared with the reference: change both together.
struct AlignmentRule {
  static constexpr int kFloorFrames = 5;
  static constexpr double kFloorPercentile = 0.01;
  static constexpr double kParallelTolerance = 1e-24;  // |u x e_z|^2 below this: u is +-z already
};

// R taking -gravity/|gravity| to +z. kInvalidArgument for a zero or non-finite vector.
Expected<Eigen::Matrix3d> up_rotation(const Eigen::Vector3d& gravity);

// 4x4 product with every entry summed left to right (no BLAS reordering, no FMA).
Eigen::Matrix4d matmul4_ordered(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b);

// Appends the aligned height of every pixel with raw depth != 0 (row-major) to `heights`:
// p_cam = (((u - cx) d) / fx, ((v - cy) d) / fy, d), d = raw / depth_shift (a pinhole K);
// z = ((M20 x + M21 y) + M22 z) + M23 with M = Rot4 * T_i (matmul4_ordered).
void append_heights(const uint16_t* depth, uint32_t width, uint32_t height, double depth_shift,
                    const Eigen::Matrix4d& depth_cam2img, const Eigen::Matrix4d& m, std::vector<double>* heights);

// The floor: heights[floor(kFloorPercentile * (n - 1))] of the sorted heights; 0 when empty.
double floor_height(std::vector<double>& heights);

// A from the rule above, given R (up_rotation), T_0 and the floor height.
Eigen::Matrix4d gravity_alignment(const Eigen::Matrix3d& r, const Eigen::Matrix4d& first_cam2global, double floor);

// Parses an up direction: "+z", "z", "-y", "+x", ... or three numbers "0,0,1".
Expected<Eigen::Vector3d> parse_up_axis(std::string_view text);

}  // namespace ep::drivers
