// Depth to points on the device: one 16-bit depth image in, points in the axis-aligned world
// frame out, stride-sampled to a per-frame budget (tools/reference/NOTES.md sections 1.1 and 2).
//
//   raw      = depth[v][u]; a frame's "invalid raw value" (7-Scenes: 65535) counts as 0
//   valid    = raw != 0, and min <= raw / depth_shift <= max when range limits are on
//   d        = raw / depth_shift                        (float64)
//   x, y, z  = ((u - cx) * d) / fx, ((v - cy) * d) / fy, d
//   p_r      = ((M_r0 x + M_r1 y) + M_r2 z) + M_r3      (float64, nothing fused), then float32
// with M = A * T_cam2world (axis alignment times the camera-to-world pose, world_from_camera()).
// Valid pixels are enumerated row-major (v outer, u inner); with n of them and budget B, the
// points written are all n in order when n <= B, else those of rank (i * n) div B for i < B
// (64-bit integer arithmetic), in that order. Rows are vec4 (xyz, w = 0); their number goes to a
// device counter, so ops/voxel_hash.h's record_voxelize can take them with indirect dispatch.
//
// Exactness: with float64 on the device (shaderFloat64) the points are bit-equal to the
// reference's float32 points. The float32 variant, for devices without it, computes the same
// formula in float32 (GLSL division is not correctly rounded): not bit-exact, within a few
// float32 ulps of the metres values. Which pixels are valid and which are sampled is exact in
// every variant (integer tests; the range limits become raw-value bounds on the host).
//
// Per-frame values (image size, intrinsics, M, depth_shift, invalid value, range limits,
// budget) reach the shaders through a small host-visible parameter block that the host writes
// before each submit (encode_depth_frame), so the command buffers are recorded once.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/vk/graph.h"

namespace ep::ops {

enum class DepthPointsVariant : uint8_t {
  kAuto,      // kExactF64 when the device has float64, else kFloat32
  kExactF64,  // bit-exact; kUnsupported without shaderFloat64
  kFloat32,   // float32 arithmetic throughout
};

// Start-up sizes and choices; everything the op allocates follows from them.
struct DepthPointsConfig {
  uint32_t max_width = 640, max_height = 480;  // any frame up to these
  uint32_t point_capacity = 10000;             // output rows; a frame's budget is at most this
  DepthPointsVariant variant = DepthPointsVariant::kAuto;
  bool int64_index = true;  // 64-bit sampling indices with shaderInt64; false (or no shaderInt64):
                            // the 32-bit-safe path, same results
  uint32_t pixel_capacity() const { return max_width * max_height; }
};

// Bytes of the tensors the op reads and writes.
uint64_t depth_points_depth_bytes(const DepthPointsConfig& c);   // uint16 pixels, 2 per uint32 word (padded)
uint64_t depth_points_output_bytes(const DepthPointsConfig& c);  // vec4 rows
uint64_t depth_points_param_bytes();                             // the per-frame parameter block

// Scratch: per chunk of 16 pixels its valid count and their prefix sum (the rank of its first
// valid pixel), and the scan's block totals.
struct DepthPointsScratch {
  static constexpr uint32_t kChunk = 16;
  vk::View chunk_counts, prefix, scan_blocks;
  static uint32_t chunks(const DepthPointsConfig& c) { return (c.pixel_capacity() + kChunk - 1) / kChunk; }
  static uint64_t chunk_bytes(const DepthPointsConfig& c) { return uint64_t(chunks(c)) * 4; }  // chunk_counts, prefix each
  static uint64_t scan_block_bytes(const DepthPointsConfig& c);
};

// Device counters the op writes (indices into a uint32 counts tensor).
struct DepthPointsCounters {
  uint32_t chunks = 0;  // ceil(W * H / 16) of this frame (the prefix scan's element count)
  uint32_t valid = 0;   // valid pixels n, before sampling
  uint32_t points = 0;  // points written, min(n, budget): the voxelizer's in_count
};

// One frame's parameters.
struct DepthFrame {
  uint32_t width = 0, height = 0;                        // 1..max_width, 1..max_height
  double fx = 0, fy = 0, cx = 0, cy = 0;                 // pinhole depth intrinsics, pixels
  std::array<double, 16> world_from_camera = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};  // M, row-major
  double depth_shift = 1000;                             // raw units per metre (> 0)
  uint32_t invalid_raw = 0;                              // a raw value meaning "no depth" (65535); 0: none
  bool range_limits = false;                             // off by default, as the official code
  double min_depth_m = 0, max_depth_m = 0;               // kept: min <= d <= max, inclusive
  uint32_t budget = 0;                                   // at most this many points, <= point_capacity
};

// The parameter block as the shaders read it (std430); encode_depth_frame fills it.
struct DepthPointsParamBlock {
  uint32_t width, height, raw_lo, raw_hi;  // valid raws: raw_lo <= raw <= raw_hi, raw != invalid
  uint32_t invalid_raw, budget, reserved[2];
  float k32[4];      // fx, fy, cx, cy (float32 variant)
  float shift32[4];  // depth_shift, 0, 0, 0
  float m32[12];     // rows 0..2 of M
  double k64[4];     // fx, fy, cx, cy
  double m64[12];    // rows 0..2 of M
  double shift64[2]; // depth_shift, 0
};

// Checks `f` against the capacities and writes its block. Allocation-free (frame loop).
Status encode_depth_frame(const DepthPointsConfig& c, const DepthFrame& f, DepthPointsParamBlock* out);

// M = A * T as a float64 4x4 product, row-major, every entry summed left to right:
// M[i][j] = ((A[i][0] T[0][j] + A[i][1] T[1][j]) + A[i][2] T[2][j]) + A[i][3] T[3][j].
std::array<double, 16> world_from_camera(const std::array<double, 16>& axis_align,
                                         const std::array<double, 16>& cam2world);

// Records the op: valid counts per 16-pixel chunk, their prefix scan (ops/prefix_scan.h), and
// the sampled unprojection, one invocation per output row (5 dispatches, fixed grids over the
// pixel and point capacities). `depth` holds the
// frame's W * H uint16 pixels row-major, tightly packed (past them: anything); `params` the
// block (depth_points_param_bytes()); `points` receives up to point_capacity vec4 rows, and
// nothing past the frame's count; the counters need distinct slots.
Status record_depth_points(vk::GraphBuilder& g, const DepthPointsConfig& c, vk::View depth, vk::View params,
                           const DepthPointsScratch& scratch, vk::View points, vk::View counts,
                           const DepthPointsCounters& counters);

// Whether record_depth_points gives bit-exact points on this device with `c`.
bool depth_points_bit_exact(const vk::Context& ctx, const DepthPointsConfig& c);

// The deterministic stride sample: all n indices when n <= budget, else (i * n) div budget.
void stride_sample_reference(uint32_t n, uint32_t budget, std::vector<uint32_t>* indices);

// CPU reference: the float64 rule above; `points_xyz4` gets the sampled points (w = 0).
// Returns the number of valid pixels n.
uint32_t depth_points_reference(const DepthFrame& f, const uint16_t* depth, std::vector<float>* points_xyz4);

}  // namespace ep::ops
