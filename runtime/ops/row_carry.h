// Per-row state carried over a coordinate set that is rebuilt every frame (the fused levels of
// the rolling map: after voxels are evicted a level's rows may come in another order): each
// row of the previous frame hands its state (a [rows][C] float block and a word, e.g. the
// window's image sums and valid-view counts) to this frame's row of the same coordinate,
// found through this frame's hash table; this frame's rows without one start at zero and are
// flagged fresh (they need every window view added), rows whose coordinate is gone are
// dropped. The previous coordinates and row count are state the op keeps up to date. With the
// same rows in the same order (nothing evicted) the state is unchanged and only the rows
// appended this frame are fresh. Exact: state is moved, never recomputed.
#pragma once

#include <cstdint>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/ops/kernel_map.h"
#include "embodied/ops/voxel_hash.h"
#include "embodied/vk/graph.h"

namespace ep::ops {

struct RowCarryParams {
  uint32_t channels = 0;    // of the float block (padded to vec4s)
  uint32_t capacity = 0;    // rows
  uint32_t rows_count = 0;  // counts[] slot: this frame's rows
  uint32_t prev_count = 0;  // counts[] slot: the previous frame's rows (updated by the op)
};

// prev_coords: ivec4 [capacity] (state); scratch_state / scratch_words: [capacity][C4] vec4 and
// [capacity] words (activations); fresh: a word per row.
struct RowCarryBuffers {
  vk::View prev_coords, scratch_state, scratch_words, fresh;
};

Status record_row_carry(vk::GraphBuilder& g, const RowCarryParams& p, vk::View coords, const VoxelTable& table,
                        vk::View state, vk::View words, const RowCarryBuffers& b, vk::View counts);

// Reference: state rows [rows][channels] unpadded.
void row_carry_reference(uint32_t channels, const std::vector<Coord>& prev_coords, const std::vector<float>& prev_state,
                         const std::vector<uint32_t>& prev_words, const std::vector<Coord>& coords,
                         std::vector<float>* state, std::vector<uint32_t>* words, std::vector<uint32_t>* fresh);

}  // namespace ep::ops
