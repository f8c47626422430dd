// What the dense 3D convolution tests (the direct one, test_conv3d.cpp, and Winograd,
// test_winograd3d.cpp) share: their shapes, the packed weights as one tensor per chunk, and the
// device run of one convolution on guarded C4 volumes.
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/ops/conv3d.h"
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

}  // namespace ep::test
