// One point-to-plane ICP step's sums on the device (shaders/icp_reduce.comp): every source
// pixel of a pyramid level is associated projectively with the model's pixel and its
// contribution to the 6x6 normal equations summed, per workgroup; the host adds the groups'
// partial sums in float64 and solves (odometry/icp_solver.h).
//
// For source pixel (u, v) with depth z > 0 and a normal n_s (w = 1), at level l, against the
// model's level lm >= l (the model may be kept coarser than the finest source level):
//   p = ((u - cx) z inv_fx, (v - cy) z inv_fy, z);  q = R p + t   (source -> model camera)
//   the model pixel: (mu, mv) = the pixel whose centre is nearest to fx q.x / q.z + cx (and y;
//     level lm's intrinsics),
//     decided by multiplications only: mu = floor(x + 0.5) from the division, then moved by one
//     while fx q.x - (mu - cx) q.z lies outside [-q.z / 2, q.z / 2) (likewise mv), so the
//     device and the reference agree on every association;
//   the model point m = unproject(mu, mv, z_m) with z_m > 0 and a normal n_m (w = 1);
//   gates: |q - m|^2 <= max_distance^2 and n_m . (R n_s) >= min_normal_cos;
//   residual r = n_m . (q - m); weight w = 1 for |r| <= huber, huber / |r| beyond (Huber);
//   J = (q x n_m, n_m): the derivative of r for q -> q + omega x q + v.
// Sums per group (32 floats): H (upper triangle of J J^T w, row by row, 21), J w r (6), w r^2,
// inliers, r^2, the valid source pixels (depth and normal), 0. Decisions (association, gates)
// use correctly rounded multiplies and adds only (`precise`), so they are bit-equal with the
// reference; the sums differ by float32 rounding.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/ops/depth_pyramid.h"
#include "embodied/vk/graph.h"

namespace ep::ops {

inline constexpr uint32_t kIcpSums = 32;
enum IcpSum : uint32_t {
  kIcpHessian = 0,     // 21 values
  kIcpGradient = 21,   // 6 values
  kIcpWeightedSquares = 27,
  kIcpInliers = 28,
  kIcpSquares = 29,
  kIcpValidSource = 30,
};

// One step's values (a parameter block, host-written before each submit).
struct IcpStep {
  std::array<double, 12> source_to_model = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0};  // rows 0..2 of a 4x4
  double max_distance_m = 0.1;
  double min_normal_cos = 0.8;
  double huber_m = 0.01;
};

struct IcpStepBlock {
  float rt[12];  // rows of [R | t]
  float max_distance2, min_normal_cos, huber;
  float inv_fx0, inv_fy0;  // 1 / level-0 focal lengths (level l: times 2^l)
  uint32_t reserved[3];
};
static_assert(sizeof(IcpStepBlock) == 80);

Status encode_icp_step(const DepthCameraBlock& camera, const IcpStep& s, IcpStepBlock* out);
inline uint64_t icp_step_bytes() { return sizeof(IcpStepBlock); }

// Workgroups of 128 invocations, each group summing a band of rows of the level (each
// invocation every 128th pixel of a row): about kIcpTargetGroups bands for a level of `rows`.
inline constexpr uint32_t kIcpTargetGroups = 60;
uint32_t icp_rows_per_group(uint32_t rows);
uint32_t icp_groups(uint32_t rows);
inline uint64_t icp_partial_bytes(uint32_t rows) { return uint64_t(icp_groups(rows)) * kIcpSums * 4; }

// Sums of level `level` of the source (depth, normals) against level `model_level` of the model.
Status record_icp_reduce(vk::GraphBuilder& g, const DepthPyramidConfig& c, uint32_t level, uint32_t model_level,
                         vk::View camera, vk::View step, vk::View source_depth, vk::View source_normals,
                         vk::View model_depth, vk::View model_normals, vk::View partials);

// CPU reference: the same decisions; the sums in float64 (all kIcpSums values).
std::array<double, kIcpSums> icp_reduce_reference(const DepthCameraBlock& camera, const IcpStepBlock& step,
                                                  uint32_t level, uint32_t model_level, const float* source_depth,
                                                  const float* source_normals, const float* model_depth,
                                                  const float* model_normals);

}  // namespace ep::ops
