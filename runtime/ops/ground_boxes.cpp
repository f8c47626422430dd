#include "embodied/ops/ground_boxes.h"

#include <algorithm>
#include <bit>
#include <cmath>

#include "embodied/ops/dispatch_grid.h"

namespace ep::ops {
namespace {

struct Push {
  uint32_t rows, count_index;
  float voxel_size, min_size;
  uint32_t words = 0;
};

// Unused bindings get 4 bytes of a bound tensor; `words_in` / `words_out` default to `out`.
Status dispatch(vk::GraphBuilder& g, uint32_t mode, uint32_t rows, const Push& push, vk::View coords, uint64_t coord_bytes,
                vk::View delta, uint64_t delta_bytes, vk::View out, uint64_t out_bytes, vk::View source, vk::View score,
                uint64_t score_bytes, vk::View mask, vk::View counts, uint64_t count_bytes, vk::View words_in = {},
                uint64_t in_bytes = 4, vk::View words_out = {}, uint64_t words_out_bytes = 4, uint64_t items = 0) {
  if (!rows) return Status(StatusCode::kInvalidArgument, "ground boxes: no rows");
  if (!words_in.valid()) words_in = coords;
  if (!words_out.valid()) words_out = out;
  const vk::Arg args[] = {vk::in(coords, coord_bytes),       vk::in(delta, delta_bytes), vk::out(out, out_bytes),
                          vk::in(source, uint64_t(rows) * 4), vk::in(score, score_bytes), vk::out(mask, uint64_t(rows) * 4),
                          vk::in(counts, count_bytes),        vk::in(words_in, in_bytes), vk::out(words_out, words_out_bytes)};
  return g.dispatch("ground_boxes", {mode}, args, &push, sizeof(push), grid_1d(items ? items : rows, 64));
}

}  // namespace

Status record_voxel_xyz(vk::GraphBuilder& g, uint32_t rows, float voxel_size, vk::View coords, vk::View out) {
  const uint64_t b = uint64_t(rows) * 16;
  return dispatch(g, 0, rows, {rows, 0, voxel_size, 0.f}, coords, b, coords, b, out, b, coords, coords, 4, out, coords, 4);
}

Status record_box_decode(vk::GraphBuilder& g, uint32_t rows, float voxel_size, float min_size, vk::View seeds,
                         vk::View delta, vk::View boxes) {
  const uint64_t c = uint64_t(rows) * 16, d = uint64_t(rows) * kBoxRowFloats * 4;
  return dispatch(g, 1, rows, {rows, 0, voxel_size, min_size}, seeds, c, delta, d, boxes, d, seeds, seeds, 4, boxes, seeds, 4);
}

Status record_query_mask(vk::GraphBuilder& g, uint32_t rows, vk::View source, vk::View scores, uint32_t score_rows,
                         vk::View counts, uint32_t count_index, vk::View mask) {
  const uint64_t r = uint64_t(rows) * 4;
  return dispatch(g, 2, rows, {rows, count_index, 0.f, 0.f}, source, 4, source, 4, mask, r, source, scores,
                  uint64_t(score_rows) * 4, mask, counts, uint64_t(count_index + 1) * 4);
}

Status record_query_order(vk::GraphBuilder& g, uint32_t rows, vk::View source, vk::View scores, uint32_t score_rows,
                          vk::View counts, uint32_t count_index, vk::View perm) {
  const uint64_t r = uint64_t(rows) * 4;
  return dispatch(g, 3, rows, {rows, count_index, 0.f, 0.f, 0}, source, 4, source, 4, perm, r, source, scores,
                  uint64_t(score_rows) * 4, perm, counts, uint64_t(count_index + 1) * 4, source, 4, perm, r);
}

Status record_gather_rows(vk::GraphBuilder& g, uint32_t rows, uint32_t words, vk::View perm, vk::View in, uint64_t in_rows,
                          vk::View out) {
  if (!words) return Status(StatusCode::kInvalidArgument, "gather rows: no words");
  const uint64_t o = uint64_t(rows) * words * 4;
  return dispatch(g, 4, rows, {rows, 0, 0.f, 0.f, words}, perm, 4, perm, 4, out, o, perm, perm, 4, out, perm, 4, in,
                  in_rows * words * 4, out, o, uint64_t(rows) * words);
}

void query_order_reference(uint32_t rows, uint32_t count, const uint32_t* source, const float* scores, uint32_t* perm) {
  const uint32_t n = std::min(count, rows);
  for (uint32_t q = n; q < rows; ++q) perm[q] = q;
  for (uint32_t q = 0; q < n; ++q) {
    uint32_t rank = 0;
    for (uint32_t j = 0; j < n; ++j) {
      const float t = scores[source[j]], s = scores[source[q]];
      rank += (t > s || (t == s && j < q)) ? 1 : 0;
    }
    perm[rank] = q;
  }
}

void box_decode_reference(float voxel_size, float min_size, const int32_t seed[3], const float delta[9], float box[9]) {
  for (int i = 0; i < 3; ++i) {
    box[i] = delta[i] + float(seed[i]) * voxel_size;
    box[3 + i] = std::max(std::exp(delta[3 + i]), min_size);
    box[6 + i] = delta[6 + i];
  }
}

}  // namespace ep::ops
