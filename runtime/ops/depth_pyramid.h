// The depth pyramid of the odometry (shaders/depth_pyramid.comp): a 16-bit depth image in
// metres, edge-preserving smoothed, halved level by level, with a normal map per level.
//
//   convert    d = float(raw) * inv_shift (metres; raw 0 or d outside [min, max] is 0, none);
//              `metres` gets d, `filtered` the bilateral mean over the (2R+1)^2 window of the
//              valid taps q: weight exp(-(du^2 + dv^2) space - (q - d)^2 depth), 0 where d is 0.
//   downsample level l -> l+1 (each side halved, rounding down): of the 2x2 block at (2u, 2v)
//              the mean of the valid values within abs + rel * m of their minimum m (taken in
//              the order (0,0), (1,0), (0,1), (1,1)); 0 when none is valid. Averaging across
//              a depth edge would invent a surface between the two.
//   normals    level l: P(u, v) = ((u - cx_l) z / fx_l, (v - cy_l) z / fy_l, z); the unit normal
//              of (P(u, v+1) - P(u, v-1)) x (P(u+1, v) - P(u-1, v)), turned to face the camera
//              (n . P <= 0), as (nx, ny, nz, 1); (0, 0, 0, 0) at the border, where a neighbour
//              is missing, or where one differs from z by more than jump_rel * z.
// Level l intrinsics: fx_l = fx / 2^l, fy_l = fy / 2^l, cx_l = (cx + 0.5) / 2^l - 0.5 (pixel
// centres of the 2x2 blocks), likewise cy_l. Images are row-major and tightly packed at the
// frame's size, which may be anything up to the capacity; nothing past it is written.
// Every per-frame value is in the camera block (encode_depth_camera), so the command buffers
// are recorded once.
#pragma once

#include <cstdint>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/vk/graph.h"

namespace ep::ops {

inline constexpr uint32_t kMaxDepthLevels = 4;

struct DepthPyramidConfig {
  uint32_t max_width = 640, max_height = 480;
  uint32_t levels = 3;            // 1..kMaxDepthLevels
  uint32_t bilateral_radius = 2;  // R: a (2R+1)^2 window, 0..4
};

// One frame's values.
struct DepthCamera {
  uint32_t width = 0, height = 0;  // level 0, within the capacity
  double depth_shift = 1000;       // raw units per metre
  double min_depth_m = 0.1, max_depth_m = 6.0;
  double sigma_space_px = 2.0, sigma_depth_m = 0.03;  // bilateral
  double downsample_abs_m = 0.005, downsample_rel = 0.02;
  double normal_jump_rel = 0.05;
  double fx = 0, fy = 0, cx = 0, cy = 0;  // level-0 pinhole intrinsics
};

// The camera block as the shaders read it (std430).
struct DepthCameraBlock {
  uint32_t width, height;
  float inv_shift, min_depth, max_depth;
  float space, depth;                  // 1 / (2 sigma^2) of the bilateral kernels
  float downsample_abs, downsample_rel;
  float jump_rel;
  float fx, fy, cx, cy;
  uint32_t reserved[2];
};
static_assert(sizeof(DepthCameraBlock) == 64);

// A level's size and intrinsics, as the shaders compute them (float32).
struct LevelCamera {
  uint32_t width = 0, height = 0;
  float fx = 0, fy = 0, cx = 0, cy = 0;
};
LevelCamera level_camera(const DepthCameraBlock& b, uint32_t level);

uint64_t depth_raw_bytes(const DepthPyramidConfig& c);                   // uint16 pixels, 2 per word
uint64_t depth_level_bytes(const DepthPyramidConfig& c, uint32_t level);  // float per pixel
uint64_t depth_normal_bytes(const DepthPyramidConfig& c, uint32_t level); // vec4 per pixel
inline uint64_t depth_camera_bytes() { return sizeof(DepthCameraBlock); }

// Checks `f` against `c` (size, finite positive scale and focal lengths, min <= max, sigmas > 0)
// and writes the block. Allocation-free.
Status encode_depth_camera(const DepthPyramidConfig& c, const DepthCamera& f, DepthCameraBlock* out);

Status check_depth_pyramid_config(const DepthPyramidConfig& c);

// convert: `raw` (depth_raw_bytes) to `metres` and `filtered` (level 0).
Status record_depth_convert(vk::GraphBuilder& g, const DepthPyramidConfig& c, vk::View raw, vk::View camera,
                            vk::View metres, vk::View filtered);
// downsample: level `level` in `in` to level + 1 in `out`.
Status record_depth_downsample(vk::GraphBuilder& g, const DepthPyramidConfig& c, uint32_t level, vk::View camera,
                               vk::View in, vk::View out);
// normals of level `level`.
Status record_depth_normals(vk::GraphBuilder& g, const DepthPyramidConfig& c, uint32_t level, vk::View camera,
                            vk::View depth, vk::View normals);

// CPU references, the same float32 arithmetic (the shaders' exp and division differ from
// these by a few ulps).
void depth_convert_reference(const DepthCameraBlock& b, uint32_t radius, const uint16_t* raw, float* metres,
                             float* filtered);
void depth_downsample_reference(const DepthCameraBlock& b, uint32_t level, const float* in, float* out);
void depth_normals_reference(const DepthCameraBlock& b, uint32_t level, const float* depth, float* normals);

}  // namespace ep::ops
