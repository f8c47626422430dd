// Kernel maps for MinkowskiEngine-style sparse convolutions: for every output row and kernel
// offset, the input row at coord(o) + offset * t_in, or none. Built on the device from the hash
// table of the input set (ops/voxel_hash.h), per frame, for the rows counted on the device.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/ops/voxel_hash.h"
#include "embodied/vk/graph.h"

namespace ep::ops {

constexpr uint32_t kNoRow = 0xFFFFFFFFu;

struct KernelMapParams {
  uint32_t kernel = 3;         // per axis: 3 (offsets -t, 0, +t), 2 (0, +t) or 1 (0)
  int32_t input_stride = 1;    // t_in, in input-voxel units
  uint32_t out_capacity = 0;
  uint32_t out_count_index = 0;  // counts[] slot with the output rows
  uint32_t volume() const { return kernel * kernel * kernel; }
};

// nbr: uint32 [out_capacity][volume]; coords_out: ivec4 rows; `input` is the input set's table.
Status record_kernel_map(vk::GraphBuilder& g, const KernelMapParams& p, vk::View coords_out, const VoxelTable& input,
                         vk::View nbr, vk::View counts);

using Coord = std::array<int32_t, 3>;
// CPU reference: `input` maps coordinates to rows.
void kernel_map_reference(const KernelMapParams& p, const std::vector<Coord>& out_coords,
                          const std::map<Coord, uint32_t>& input, std::vector<uint32_t>* nbr);

}  // namespace ep::ops
