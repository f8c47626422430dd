// The FCAF3D head's per-row scores on the device:
//  - record_row_scores: from predictor rows [center, reg(12), cls(C), ...], the max class logit
//    (the next level's prune score) and the nms_pre key sigmoid(max logit) * sigmoid(center);
//  - record_prune_scores: MinkowskiEngine's trilinear interpolation of the coarse level's prune
//    score at each query row (missing neighbours add 0, no renormalisation).
#pragma once

#include <cstdint>
#include <map>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/ops/kernel_map.h"
#include "embodied/ops/voxel_hash.h"
#include "embodied/vk/graph.h"

namespace ep::ops {

struct RowScoreParams {
  uint32_t capacity = 0, count_index = 0;
  uint32_t row_floats = 0;   // floats per predictor row (multiple of 4)
  uint32_t cls_offset = 13;  // first class logit in a row
  uint32_t classes = 0;
};
Status record_row_scores(vk::GraphBuilder& g, const RowScoreParams& p, vk::View pred, vk::View max_logit,
                         vk::View nms_key, vk::View counts);

struct PruneScoreParams {
  uint32_t capacity = 0, count_index = 0;  // query rows
  int32_t coarse_stride = 2;               // T (queries are at T / 2)
  uint32_t coarse_capacity = 0;
};
Status record_prune_scores(vk::GraphBuilder& g, const PruneScoreParams& p, vk::View query_coords,
                           const VoxelTable& coarse_table, vk::View coarse_score, vk::View out_score, vk::View counts);

void row_scores_reference(const RowScoreParams& p, uint32_t rows, const float* pred, float* max_logit, float* nms_key);
void prune_scores_reference(int32_t coarse_stride, const std::vector<Coord>& query, const std::map<Coord, uint32_t>& coarse,
                            const std::vector<float>& coarse_score, std::vector<float>* out);

}  // namespace ep::ops
