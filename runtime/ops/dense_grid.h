// Between sparse rows and the dense C4 volume ([C/4][X][Y][Z][4], ops/conv3d.h) of the
// occupancy network (shaders/dense_grid.comp):
//  - densify: the rows of a sparse tensor whose coordinates are multiples of `cell` (MinkResNet's
//    last level, stride 64 = one 0.16 m cell) written to their cells' channel planes, every other
//    cell 0 (MinkowskiEngine's dense() with min_coordinate 0); rows outside the grid are skipped;
//  - argmax: per cell the index of the largest of C channels, the first on ties (the labels).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/vk/graph.h"

namespace ep::ops {

struct DensifyParams {
  uint32_t channels = 0;         // feature channels (a multiple of 4)
  uint32_t capacity = 0;         // sparse rows
  uint32_t rows_count = 0;       // counts[] slot with this frame's rows
  int32_t cell = 64;             // coordinate units per cell
  uint32_t x = 0, y = 0, z = 0;  // grid cells
  uint32_t channel_offset = 0;   // first volume channel written (a multiple of 4)
  uint64_t cells() const { return uint64_t(x) * y * z; }
};

// coords: ivec4 rows; feats [rows][C/4] vec4; volume: a C4 volume with at least
// channel_offset + channels channels. Zeroes its planes [channel_offset, +channels) first.
Status record_densify(vk::GraphBuilder& g, const DensifyParams& p, vk::View coords, vk::View feats, vk::View volume,
                      vk::View counts);

// labels[cell] = argmax_c volume[c][cell] over c < channels (uint32 per cell).
Status record_channel_argmax(vk::GraphBuilder& g, uint32_t channels, uint64_t cells, vk::View volume, vk::View labels);

// References on unpadded [C][cells] volumes.
void densify_reference(const DensifyParams& p, const std::vector<std::array<int32_t, 3>>& coords, const float* feats,
                       float* volume_cxyz);
void channel_argmax_reference(uint32_t channels, uint64_t cells, const float* volume_cxyz, uint32_t* labels);

}  // namespace ep::ops
