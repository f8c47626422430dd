// What the dense 3D convolution tests (the direct one, test_conv3d.cpp, Winograd,
// test_winograd3d.cpp, and the implicit GEMM, test_conv3d_gemm.cpp) share: their shapes, the
// packed weights as one tensor per chunk, the device run of one convolution on guarded C4
// volumes, and the case runner of the two forms that run on a Winograd3dPlan.
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/ops/conv3d.h"
#include "embodied/ops/winograd3d.h"
#include "embodied/vk/context.h"
#include "embodied/vk/graph.h"
#include "embodied/vk/kernel_cache.h"

namespace ep::test {

ops::Conv3dShape volume_shape(uint32_t cin, uint32_t x, uint32_t y, uint32_t z, uint32_t cout, uint32_t kernel,
                              uint32_t stride, uint32_t pad);

// The packed weights, one tensor's data per chunk of output blocks, as the networks place them;
// with `fp16` stored as halves that travel as float-sized words.
std::vector<std::vector<float>> weight_chunks(std::span<const float> packed, const ops::Conv3dChunks& chunks,
                                              uint64_t block_floats, bool fp16);

struct VolumeRun {
  std::vector<float> got;  // the output, channel-major (cxyz)
  bool guards = false;     // the output's and every weight chunk's guard words are intact
  uint32_t dispatches = 0;
};

// Records an op on guarded tensors (x: the input, w: one view per weight chunk, b: the packed
// bias, res: the residual, out), as `record` does it.
using RecordVolumeOp = std::function<Status(vk::GraphBuilder& g, vk::View x, std::span<const vk::View> w, vk::View b,
                                            vk::View res, vk::View out)>;

// Moves x (s.cin channels over the input cells) and res (s.cout over the output cells) from
// cxyz to C4, records the op, runs it, and gives the output back in cxyz; the output's padding
// channels must stay exactly zero (a residual holds zeros there too).
VolumeRun run_volume_op(vk::Context& ctx, vk::KernelCache& kc, const ops::Conv3dShape& s, std::span<const float> x,
                        std::span<const float> res, std::span<const float> packed_bias,
                        const std::vector<std::vector<float>>& weights, const RecordVolumeOp& record);

// A form of the convolution computed from a Winograd3dPlan (Winograd, the implicit GEMM): how it
// plans, packs, computes in double from its packed weights, and records.
struct PlannedForm {
  std::function<Expected<ops::Winograd3dPlan>(const vk::DeviceLimits&, const vk::DeviceFeatures&,
                                              const ops::Conv3dShape&, bool fp16, ops::Winograd3dTile)>
      plan;
  std::function<Status(const ops::Winograd3dPlan&, const float* weight, uint32_t first_block, uint32_t block_count,
                       std::span<float> packed)>
      pack;
  std::function<void(const ops::Winograd3dPlan&, const ops::Conv3dOptions&, const float* input,
                     std::span<const float> packed_weights, std::span<const float> packed_bias, const float* residual,
                     float* output)>
      reference;
  std::function<Status(vk::GraphBuilder&, const ops::Winograd3dPlan&, const ops::Conv3dOptions&, vk::View input,
                       std::span<const vk::View> weights, vk::View bias, vk::View residual, vk::View output)>
      record;
  // Whether the packed weights are the kernel's own values, so that with fp16 storage the direct
  // reference sees the same halves (Winograd stores halves of the transformed weights instead).
  bool packs_kernel_values = false;
  uint32_t seed = 0;  // of the input, weights, bias and residual (seed .. seed + 3)
};

struct PlannedCase {
  ops::Conv3dShape s;
  ops::Activation act = ops::Activation::kRelu;
  ops::Residual residual = ops::Residual::kNone;
  bool fp16 = false;
  ops::Winograd3dTile tile{};
};

struct PlannedRun : VolumeRun {
  std::vector<float> want, direct;  // the form's reference, and the direct convolution's
  ops::Winograd3dPlan plan;
};

// Plans, packs (checking that each chunk packed alone is its span of the whole), computes both
// references and runs the form on the device. A plan the device refuses fails the test.
PlannedRun run_planned_case(vk::Context& ctx, vk::KernelCache& kc, const PlannedForm& form, const PlannedCase& c);

// Every tile in `tiles` plans as asked and matches the form's reference at shape `s` (fp32
// weights; 1e-4 abs / 1e-10 nmse, guard words intact).
void expect_every_tile_matches(const PlannedForm& form, std::span<const ops::Winograd3dTile> tiles,
                               const ops::Conv3dShape& s);

// The device the plan tests plan for, without one: lavapipe's limits (128 MiB bindings and
// texel buffers, 2 GiB allocations) and features (8-lane subgroup shuffles, RGBA32F and RGBA32UI
// texel buffers).
struct PlanDevice {
  vk::DeviceLimits limits;
  vk::DeviceFeatures features;
};
PlanDevice lavapipe_plan_device();

}  // namespace ep::test
