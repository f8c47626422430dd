#include "embodied/ops/head_scores.h"

#include <cmath>

#include "embodied/ops/prefix_scan.h"

namespace ep::ops {
namespace {
struct Push {
  uint32_t count, capacity, pred_stride, cls_offset, classes, c_mask;
  int32_t coarse_stride;
};
}  // namespace

Status record_row_scores(vk::GraphBuilder& g, const RowScoreParams& p, vk::View pred, vk::View max_logit,
                         vk::View nms_key, vk::View counts) {
  if (!p.capacity || !p.classes || p.cls_offset + p.classes > p.row_floats) {
    return Status(StatusCode::kInvalidArgument, "row scores: bad row layout");
  }
  const Push push{p.count_index, p.capacity, p.row_floats, p.cls_offset, p.classes, 0, 1};
  const uint64_t w = uint64_t(p.capacity) * 4;
  const vk::Arg a[] = {vk::in(pred, w * p.row_floats), vk::out(max_logit, w), vk::out(nms_key, w),
                       vk::in(pred, w * p.row_floats), vk::in(pred, w * p.row_floats), vk::in(pred, w * p.row_floats),
                       vk::in(pred, w * p.row_floats), vk::out(nms_key, w), vk::in(counts, uint64_t(p.count_index + 1) * 4)};
  vk::View args = g.tensor("row scores args", 12, vk::MemoryCategory::kActivations);
  EP_RETURN_IF_ERROR(record_indirect_args(g, counts, p.count_index, 64, p.capacity, args));
  return g.dispatch_indirect("head_scores", {0}, a, &push, sizeof(push), args.tensor, args.offset);
}

Status record_prune_scores(vk::GraphBuilder& g, const PruneScoreParams& p, vk::View q, const VoxelTable& t,
                           vk::View coarse_score, vk::View out, vk::View counts) {
  if (!p.capacity || !p.coarse_capacity || p.coarse_stride < 2) {
    return Status(StatusCode::kInvalidArgument, "prune scores: bad shape");
  }
  const Push push{p.count_index, p.capacity, 4, 0, 1, t.slots - 1, p.coarse_stride};
  const uint64_t w = uint64_t(p.capacity) * 4;
  const vk::Arg a[] = {vk::in(coarse_score, uint64_t(p.coarse_capacity) * 4), vk::out(out, w), vk::out(out, w),
                       vk::in(q, uint64_t(p.capacity) * 16), vk::in(t.keys, VoxelTable::key_bytes(t.slots)),
                       vk::in(t.rows, VoxelTable::word_bytes(t.slots)), vk::in(coarse_score, uint64_t(p.coarse_capacity) * 4),
                       vk::out(out, w), vk::in(counts, uint64_t(p.count_index + 1) * 4)};
  vk::View args = g.tensor("prune scores args", 12, vk::MemoryCategory::kActivations);
  EP_RETURN_IF_ERROR(record_indirect_args(g, counts, p.count_index, 64, p.capacity, args));
  return g.dispatch_indirect("head_scores", {1}, a, &push, sizeof(push), args.tensor, args.offset);
}

void row_scores_reference(const RowScoreParams& p, uint32_t rows, const float* pred, float* max_logit, float* nms_key) {
  for (uint32_t r = 0; r < rows; ++r) {
    const float* row = pred + size_t(r) * p.row_floats;
    float m = row[p.cls_offset];
    for (uint32_t c = 1; c < p.classes; ++c) m = std::max(m, row[p.cls_offset + c]);
    max_logit[r] = m;
    nms_key[r] = 1.f / (1.f + std::exp(-m)) * (1.f / (1.f + std::exp(-row[0])));
  }
}

void prune_scores_reference(int32_t T, const std::vector<Coord>& query, const std::map<Coord, uint32_t>& coarse,
                            const std::vector<float>& coarse_score, std::vector<float>* out) {
  out->assign(query.size(), 0.f);
  for (size_t r = 0; r < query.size(); ++r) {
    Coord lower;
    for (int a = 0; a < 3; ++a) lower[a] = int32_t(std::floor(double(query[r][a]) / T)) * T;
    float s = 0.f;
    for (int n = 0; n < 8; ++n) {
      const int d[3] = {(n >> 2) & 1, (n >> 1) & 1, n & 1};
      Coord corner;
      for (int a = 0; a < 3; ++a) corner[a] = lower[a] + d[a] * T;
      auto it = coarse.find(corner);
      if (it == coarse.end()) continue;
      float w = 1.f;
      for (int a = 0; a < 3; ++a) w = w * (1.f - std::fabs(float(query[r][a]) - float(corner[a])) / float(T));
      s = s + w * coarse_score[it->second];
    }
    (*out)[r] = s;
  }
}

}  // namespace ep::ops
