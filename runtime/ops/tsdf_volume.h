// A truncated signed distance volume that follows the camera (shaders/tsdf_volume.comp): the
// odometry's model of the surfaces seen so far, fused from every tracked frame (KinectFusion's
// model), in fixed memory however far the camera goes.
//
// The volume is B^3 slots of 8^3 voxels (voxel_m each), B a power of two. World block b = floor(p / (8 voxel_m))
// lives in slot b mod B (per axis, non-negative): a block that comes into view takes its slot
// from whatever block held it before (further than B blocks away), so the memory rolls with
// the camera. A slot's tag (bx, by, bz, last frame) says which block it holds; frame 0 means
// none (a reset fills the tags with 0).
//
//   mark       each `mark_stride`-th pixel's measured depth d (0 < d <= max_depth), at depths
//              d - trunc, d and d + trunc along its ray: the world block there takes its slot
//              (the first claim of the frame wins: atomicMax on the tag's frame; a block
//              different from the slot's tag empties the slot) and is listed once.
//   integrate  per listed block, per voxel centre p: q = world_to_camera p; the pixel nearest
//              to its projection (decided by multiplications, as in ops/icp_reduce.h); d there;
//              when 0 < d <= max_depth and d - q.z >= -trunc: f = min(1, (d - q.z) / trunc),
//              tsdf = (tsdf w + f) / (w + 1), w = min(w + 1, max_weight). A voxel is one uint32:
//              weight << 16 | int16(round(tsdf 32767)).
//   raycast    per pixel of a pyramid level (its intrinsics) with measured depth d: the tsdf
//              along its ray, trilinear over the corner voxels that hold a value (held by their
//              slot, weight > 0) renormalised, no sample when those carry under half the
//              interpolation weight (voxels behind a depth edge are never seen); first at z = d,
//              then at z + tsdf trunc +- voxel / 2 (the fused z-distance to the surface, a little
//              past it so that the zero is bracketed), clamped to d +- trunc, up to
//              `raycast_samples` samples in all, until two consecutive samples change sign; a
//              front face (positive towards the camera) gives the model depth by linear
//              interpolation between them; 0 where none. The search starts at the frame's own
//              measurement, so it costs 2-3 samples a pixel, not a march through the volume:
//              the model is the fused surface where this frame sees one.
// Everything that decides (slots, pixels, gates, crossings) is multiplies and adds under
// `precise`, but for the renormalisation's division (correctly rounded on lavapipe, within 2.5
// ulp elsewhere); the parity test allows for a sample moved by it. The integration uses
// host-computed reciprocals 1 / (w + 1): the device volume is bit-equal to the reference's.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/ops/depth_pyramid.h"
#include "embodied/vk/graph.h"

namespace ep::ops {

inline constexpr uint32_t kTsdfBlockSide = 8, kTsdfBlockVoxels = 512;
inline constexpr uint32_t kTsdfMaxWeight = 255;

struct TsdfConfig {
  uint32_t blocks_per_axis = 32;  // B
  double voxel_m = 0.02;
  uint32_t mark_stride = 2;       // pixels
  uint32_t raycast_samples = 4;   // at most, per ray (2..16)
  uint32_t slots() const { return blocks_per_axis * blocks_per_axis * blocks_per_axis; }
};

uint64_t tsdf_voxel_bytes(const TsdfConfig& c);  // uint32 per voxel
uint64_t tsdf_tag_bytes(const TsdfConfig& c);    // ivec4 per slot
uint64_t tsdf_list_bytes(const TsdfConfig& c);   // uint32 per slot: slot | clear << 31
// counts: [0] blocks listed this frame, [1] claims lost to another block of the same slot,
// [4..6] the integration's indirect dispatch.
inline constexpr uint64_t kTsdfCountsBytes = 32;

struct TsdfFrame {
  std::array<double, 12> camera_to_world = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0};  // rows 0..2
  double trunc_m = 0.06;
  double max_depth_m = 4.0;
  uint32_t max_weight = 64;  // 1..kTsdfMaxWeight
  uint32_t frame = 1;        // > 0, increasing: the claims of a frame
};

struct TsdfFrameBlock {
  float cam_to_world[12], world_to_cam[12];
  float voxel, inv_voxel, trunc, inv_trunc;
  float max_depth, unused, inv_fx0, inv_fy0;
  float inv_scale;   // 1 / 32767: the stored tsdf's unit
  uint32_t frame, blocks, max_weight, samples;
  uint32_t reserved[3];
  float reciprocal[kTsdfMaxWeight + 1];  // 1 / (w + 1)
};
static_assert(sizeof(TsdfFrameBlock) == 160 + 4 * (kTsdfMaxWeight + 1));

Status check_tsdf_config(const TsdfConfig& c);
Status encode_tsdf_frame(const TsdfConfig& c, const DepthCameraBlock& camera, const TsdfFrame& f, TsdfFrameBlock* out);
inline uint64_t tsdf_frame_bytes() { return sizeof(TsdfFrameBlock); }

// mark + indirect args + integrate. `metres`: level 0 of ops/depth_pyramid (the converted,
// unfiltered depth). `counts[0]` must be 0 before (the recorded sequence fills it).
Status record_tsdf_integrate(vk::GraphBuilder& g, const TsdfConfig& c, const DepthPyramidConfig& d, vk::View camera,
                             vk::View frame, vk::View metres, vk::View voxels, vk::View tags, vk::View list,
                             vk::View counts);
// The model depth at the frame's pose into `model`, at pyramid level `level`, seeded by the
// frame's depth of that level (`seed`: ops/depth_pyramid's metres at level 0, a level below).
Status record_tsdf_raycast(vk::GraphBuilder& g, const TsdfConfig& c, const DepthPyramidConfig& d, uint32_t level,
                           vk::View camera, vk::View frame, vk::View seed, vk::View voxels, vk::View tags,
                           vk::View model);

// CPU references on host copies of the tensors (voxels: slots * 512, tags: slots * 4).
// `listed`: the list entries in claim order (the device's order differs); `lost`: counts[1].
void tsdf_integrate_reference(const TsdfConfig& c, const DepthCameraBlock& camera, const TsdfFrameBlock& f,
                              const float* metres, uint32_t* voxels, int32_t* tags, std::vector<uint32_t>* listed,
                              uint32_t* lost);
void tsdf_raycast_reference(const TsdfConfig& c, const DepthCameraBlock& camera, const TsdfFrameBlock& f,
                            uint32_t level, const float* seed, const uint32_t* voxels, const int32_t* tags,
                            float* model);

}  // namespace ep::ops
