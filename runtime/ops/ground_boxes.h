// Small per-row steps of the grounding decoder:
//  - record_voxel_xyz: a voxel's min corner in metres, float(c) * voxel_size, as vec4 rows
//    (x, y, z, 0) from ivec4 coordinates (the key position embedding's input);
//  - record_box_decode: the baseline box coder of EmbodiedScan's grounding head, from each row's
//    seed voxel and 9 regression values: centre = d[0:3] + seed, size = max(exp(d[3:6]),
//    min_size), Euler = d[6:9] (used as predicted). Rows of regression values and of boxes are
//    12 floats (9 used; the box row ends with 3 zeros, the posembed's padded input);
//  - record_query_mask: the additive mask of the selected queries: 0 for a query q below the
//    selected count whose source row scored above -inf, else -inf;
//  - record_query_order / record_gather_rows: the selected queries (compacted in row order)
//    reordered by descending score, ties to the lower row, as the official top-k returns them.
//    The order matters only through mmcv's key_pos fallback (query j's position is added to text
//    key j when the text has as many rows as there are queries).
#pragma once

#include <array>
#include <cstdint>

#include "embodied/core/status.h"
#include "embodied/vk/graph.h"

namespace ep::ops {

constexpr uint32_t kBoxRowFloats = 12;

Status record_voxel_xyz(vk::GraphBuilder& g, uint32_t rows, float voxel_size, vk::View coords, vk::View out);
Status record_box_decode(vk::GraphBuilder& g, uint32_t rows, float voxel_size, float min_size, vk::View seeds,
                         vk::View delta, vk::View boxes);
// `source` [rows] rows into `scores` [score_rows]; counts[count_index] = selected queries.
Status record_query_mask(vk::GraphBuilder& g, uint32_t rows, vk::View source, vk::View scores, uint32_t score_rows,
                         vk::View counts, uint32_t count_index, vk::View mask);

// perm[rank] = q over the first counts[count_index] rows (scores[source[q]] descending, ties to
// the lower q); perm[q] = q beyond.
Status record_query_order(vk::GraphBuilder& g, uint32_t rows, vk::View source, vk::View scores, uint32_t score_rows,
                          vk::View counts, uint32_t count_index, vk::View perm);
// out[r] = in[perm[r]] for rows of `words` 32-bit words (bit exact: coordinates, floats, rows).
Status record_gather_rows(vk::GraphBuilder& g, uint32_t rows, uint32_t words, vk::View perm, vk::View in, uint64_t in_rows,
                          vk::View out);

void query_order_reference(uint32_t rows, uint32_t count, const uint32_t* source, const float* scores, uint32_t* perm);
void box_decode_reference(float voxel_size, float min_size, const int32_t seed[3], const float delta[9], float box[9]);

}  // namespace ep::ops
