// Axis alignment: the matrix A (raw world -> axis-aligned world) the models expect: z up,
// gravity-aligned, floor at z = 0, x/y centred on the first camera.
//
// When a recording gives no A (frames: with gravity-direction.txt, or an explicit --up), one is
// built by the rule below; the PyTorch reference implements the same rule, so its constants
// live here, in one place.
#pragma once

#include <Eigen/Core>

#include <span>
#include <string_view>
#include <vector>

#include "core/status.h"

namespace ep::drivers {

// Constants of the built alignment (shared with the reference; change both together).
struct AlignmentRule {
  static constexpr int kFloorFrames = 10;          // the first frames whose depth finds the floor
  static constexpr int kPixelStride = 8;           // every 8th pixel in u and v
  static constexpr double kFloorPercentile = 0.01; // the floor is the 1st percentile of heights
  static constexpr double kMinDepthM = 0.1;        // depth range used for the floor estimate
  static constexpr double kMaxDepthM = 10.0;
};

// Rotation whose rows are the aligned axes in raw-world coordinates: z = up, y = the first
// camera's viewing direction made horizontal (x right, y front, z up), x = y cross z.
// If the camera looks (almost) straight along up, its image-up direction serves as y instead.
Expected<Eigen::Matrix3d> up_alignment_rotation(const Eigen::Vector3d& up_raw, const Eigen::Matrix4d& first_cam2global);

// The full rule: rotation above; translation puts the first camera centre at x = y = 0 and the
// kFloorPercentile height of `floor_points_raw` (raw-world points) at z = 0. With no points the
// floor is put 1.5 m below the first camera (a note in the log says so).
Expected<Eigen::Matrix4d> build_up_alignment(const Eigen::Vector3d& up_raw, const Eigen::Matrix4d& first_cam2global,
                                             std::span<const Eigen::Vector3d> floor_points_raw);

// Appends the raw-world points of one depth image sampled with AlignmentRule's stride and range.
void sample_floor_points(const uint16_t* depth, uint32_t width, uint32_t height, float depth_shift,
                         const Eigen::Matrix4d& depth_cam2img, const Eigen::Matrix4d& cam2global,
                         std::vector<Eigen::Vector3d>* out);

// Parses an up direction: "+z", "z", "-y", "+x", ... or three numbers "0,0,1".
Expected<Eigen::Vector3d> parse_up_axis(std::string_view text);

}  // namespace ep::drivers
