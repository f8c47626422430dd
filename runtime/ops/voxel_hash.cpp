#include "embodied/ops/voxel_hash.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "embodied/ops/dispatch_grid.h"
#include "embodied/ops/prefix_scan.h"

namespace ep::ops {
namespace {

constexpr uint32_t kNone = 0xFFFFFFFFu;
constexpr uint32_t kLocal = 64;

struct Push {
  float origin_voxel[4];
  int32_t clamp_lo[4];
  int32_t clamp_hi[4];
  uint32_t table_mask, step, input_capacity, row_capacity;
  uint32_t in_count, rows_count, new_total, point_base, overflow, reset_rows;
  float inv_voxel;
};

struct Bindings {
  vk::View points, coords_in, coords_out, feats_out;
};

Status dispatch_mode(vk::GraphBuilder& g, uint32_t mode, const Push& push, const Bindings& b, const VoxelTable& t,
                     const VoxelScratch& s, vk::View counts, uint32_t counts_words, vk::View args) {
  const uint64_t in_words = uint64_t(push.input_capacity) * 4;
  const uint64_t rows16 = uint64_t(push.row_capacity) * 16;
  const vk::Arg a[] = {
      vk::in(b.points, in_words * 4),
      vk::in(b.coords_in, in_words * 4),
      vk::inout(t.keys, VoxelTable::key_bytes(t.slots)),
      vk::inout(t.vals, VoxelTable::word_bytes(t.slots)),
      vk::inout(t.rows, VoxelTable::word_bytes(t.slots)),
      vk::inout(s.slots, in_words),
      vk::inout(s.flags, in_words),
      vk::in(s.prefix, in_words),
      vk::out(b.coords_out, rows16),
      vk::out(b.feats_out, rows16),
      vk::inout(counts, uint64_t(counts_words) * 4),
  };
  const char* shader = g.context().features().float64 ? "voxel_hash" : "voxel_hash_f32";
  if (!g.context().features().int64_atomics) {
    return Status(StatusCode::kUnsupported, "the voxel hash needs 64-bit buffer atomics (shaderBufferInt64Atomics)");
  }
  if (mode == 6) return g.dispatch(shader, {mode}, a, &push, sizeof(push), {1, 1, 1});
  return g.dispatch_indirect(shader, {mode}, a, &push, sizeof(push), args.tensor, args.offset);
}

uint32_t counts_words(const VoxelCounters& c) {
  uint32_t m = std::max({c.in_count, c.rows, c.new_total, c.overflow});
  if (c.point_base != kNone) m = std::max(m, c.point_base);
  return m + 1;
}

Status check_table(const VoxelTable& t) {
  if (t.slots == 0 || (t.slots & (t.slots - 1))) return Status(StatusCode::kInvalidArgument, "voxel table slots must be a power of two");
  return Status::ok();
}

}  // namespace

uint32_t voxel_table_slots(uint32_t row_capacity, uint32_t inserts_per_frame) {
  uint32_t s = 64;
  while (s < 2ull * (uint64_t(row_capacity) + inserts_per_frame)) s <<= 1;
  return s;
}

void record_voxel_table_clear(vk::GraphBuilder& g, const VoxelTable& t) {
  g.fill(t.keys.tensor, t.keys.offset, VoxelTable::key_bytes(t.slots), 0xFFFFFFFFu);
  g.fill(t.vals.tensor, t.vals.offset, VoxelTable::word_bytes(t.slots), 0xFFFFFFFFu);
  g.fill(t.rows.tensor, t.rows.offset, VoxelTable::word_bytes(t.slots), 0xFFFFFFFFu);
}

Status record_voxelize(vk::GraphBuilder& g, const VoxelizeParams& p, vk::View points, const VoxelTable& table,
                       const VoxelScratch& scratch, vk::View coords_out, vk::View feats_out, vk::View counts,
                       const VoxelCounters& c) {
  EP_RETURN_IF_ERROR(check_table(table));
  if (!(p.voxel_size > 0.f) || !p.point_capacity || !p.row_capacity) {
    return Status(StatusCode::kInvalidArgument, "voxelize: voxel size and capacities must be positive");
  }
  Push push{};
  push.origin_voxel[0] = p.origin[0]; push.origin_voxel[1] = p.origin[1]; push.origin_voxel[2] = p.origin[2];
  push.origin_voxel[3] = p.voxel_size;
  push.inv_voxel = 1.0f / p.voxel_size;  // correctly rounded on the host
  for (int i = 0; i < 3; ++i) push.clamp_lo[i] = p.clamp_lo[i], push.clamp_hi[i] = p.clamp_hi[i];
  push.clamp_lo[3] = p.clamp ? 1 : 0;
  push.table_mask = table.slots - 1;
  push.step = 1;
  push.input_capacity = p.point_capacity;
  push.row_capacity = p.row_capacity;
  push.in_count = c.in_count; push.rows_count = c.rows; push.new_total = c.new_total;
  push.point_base = c.point_base; push.overflow = c.overflow; push.reset_rows = 0;
  const uint32_t words = counts_words(c);
  vk::View args = g.tensor("voxelize args", 12, vk::MemoryCategory::kActivations);
  EP_RETURN_IF_ERROR(record_indirect_args(g, counts, c.in_count, kLocal, p.point_capacity, args));
  const Bindings b{points, points, coords_out, feats_out};
  EP_RETURN_IF_ERROR(dispatch_mode(g, 0, push, b, table, scratch, counts, words, args));
  EP_RETURN_IF_ERROR(dispatch_mode(g, 2, push, b, table, scratch, counts, words, args));
  EP_RETURN_IF_ERROR(record_prefix_scan(g, p.point_capacity, scratch.flags, scratch.prefix, scratch.scan_blocks, counts,
                                        c.in_count, c.new_total));
  EP_RETURN_IF_ERROR(dispatch_mode(g, 4, push, b, table, scratch, counts, words, args));
  return dispatch_mode(g, 6, push, b, table, scratch, counts, words, args);
}

Status record_strided_set(vk::GraphBuilder& g, const StridedSetParams& p, vk::View coords_in, const VoxelTable& table,
                          const VoxelScratch& scratch, vk::View coords_out, vk::View counts, const VoxelCounters& c) {
  EP_RETURN_IF_ERROR(check_table(table));
  if (!p.step || !p.input_capacity || !p.row_capacity) {
    return Status(StatusCode::kInvalidArgument, "strided set: step and capacities must be positive");
  }
  Push push{};
  push.origin_voxel[3] = 1.f;
  push.inv_voxel = 1.f;
  push.table_mask = table.slots - 1;
  push.step = p.step;
  push.input_capacity = p.input_capacity;
  push.row_capacity = p.row_capacity;
  push.in_count = c.in_count; push.rows_count = c.rows; push.new_total = c.new_total;
  push.point_base = kNone; push.overflow = c.overflow; push.reset_rows = 1;
  VoxelCounters cc = c;
  cc.point_base = kNone;
  const uint32_t words = counts_words(cc);
  record_voxel_table_clear(g, table);
  vk::View args = g.tensor("strided set args", 12, vk::MemoryCategory::kActivations);
  EP_RETURN_IF_ERROR(record_indirect_args(g, counts, c.in_count, kLocal, p.input_capacity, args));
  const Bindings b{coords_in, coords_in, coords_out, coords_out};
  EP_RETURN_IF_ERROR(dispatch_mode(g, 1, push, b, table, scratch, counts, words, args));
  EP_RETURN_IF_ERROR(dispatch_mode(g, 3, push, b, table, scratch, counts, words, args));
  EP_RETURN_IF_ERROR(record_prefix_scan(g, p.input_capacity, scratch.flags, scratch.prefix, scratch.scan_blocks, counts,
                                        c.in_count, c.new_total));
  EP_RETURN_IF_ERROR(dispatch_mode(g, 5, push, b, table, scratch, counts, words, args));
  return dispatch_mode(g, 6, push, b, table, scratch, counts, words, args);
}

uint32_t voxelize_reference(const VoxelizeParams& p, const float* pts, uint32_t n, VoxelSetReference* set) {
  std::map<std::array<int32_t, 3>, uint32_t> seen;
  for (uint32_t r = 0; r < set->coords.size(); ++r) seen[set->coords[r]] = r;
  uint32_t dropped = 0;
  for (uint32_t i = 0; i < n; ++i) {
    if (pts[i * 4 + 3] != 0.f) continue;  // marked: skipped
    std::array<int32_t, 3> c;
    for (int a = 0; a < 3; ++a) {
      const float d = pts[i * 4 + a] - p.origin[a];
      c[a] = static_cast<int32_t>(std::floor(d / p.voxel_size));
      if (p.clamp) c[a] = std::min(std::max(c[a], p.clamp_lo[a]), p.clamp_hi[a]);
    }
    if (seen.count(c)) continue;
    if (set->coords.size() >= p.row_capacity) {
      seen[c] = kNone;
      ++dropped;
      continue;
    }
    seen[c] = static_cast<uint32_t>(set->coords.size());
    set->coords.push_back(c);
    set->feats.push_back({pts[i * 4], pts[i * 4 + 1], pts[i * 4 + 2]});
  }
  return dropped;
}

void strided_set_reference(uint32_t step, const std::vector<std::array<int32_t, 3>>& in,
                           std::vector<std::array<int32_t, 3>>* out) {
  std::map<std::array<int32_t, 3>, bool> seen;
  out->clear();
  const int32_t s = static_cast<int32_t>(step);
  for (const auto& c : in) {
    std::array<int32_t, 3> o;
    for (int a = 0; a < 3; ++a) o[a] = static_cast<int32_t>(std::floor(double(c[a]) / s)) * s;
    if (seen.emplace(o, true).second) out->push_back(o);
  }
}

}  // namespace ep::ops

namespace ep::ops {

Status record_index_rows(vk::GraphBuilder& g, vk::View coords, uint32_t capacity, const VoxelTable& table,
                         vk::View counts, uint32_t count_index, uint32_t overflow_index) {
  EP_RETURN_IF_ERROR(check_table(table));
  Push push{};
  push.origin_voxel[3] = 1.f;
  push.inv_voxel = 1.f;
  push.table_mask = table.slots - 1;
  push.step = 1;
  push.input_capacity = capacity;
  push.row_capacity = capacity;
  push.in_count = count_index;
  push.rows_count = count_index;
  push.new_total = count_index;
  push.point_base = kNone;
  push.overflow = overflow_index;
  record_voxel_table_clear(g, table);
  vk::View args = g.tensor("index rows args", 12, vk::MemoryCategory::kActivations);
  EP_RETURN_IF_ERROR(record_indirect_args(g, counts, count_index, kLocal, capacity, args));
  // Unused bindings point at the table words (any valid range will do).
  VoxelScratch s{table.vals, table.vals, table.vals, table.vals};
  const Bindings b{coords, coords, coords, coords};
  VoxelCounters c{count_index, count_index, count_index, kNone, overflow_index};
  return dispatch_mode(g, 7, push, b, table, s, counts, counts_words(c), args);
}

}  // namespace ep::ops
