#include "embodied/ops/sparse_union.h"

#include <algorithm>
#include <map>

#include "embodied/ops/prefix_scan.h"

namespace ep::ops {
namespace {
struct Push {
  uint32_t c4, a_mask, a_count, a_capacity, b_count, b_capacity, new_total, u_count, u_capacity, overflow;
};
}  // namespace

Status record_sparse_union(vk::GraphBuilder& g, const SparseUnionParams& p, vk::View a_coords, vk::View a_feats,
                           const VoxelTable& a_table, vk::View b_coords, vk::View b_feats,
                           const SparseUnionScratch& s, vk::View u_coords, vk::View u_feats, vk::View counts) {
  if (!p.channels || !p.a_capacity || !p.b_capacity || !p.u_capacity) {
    return Status(StatusCode::kInvalidArgument, "sparse union: empty shape");
  }
  const uint32_t c4 = (p.channels + 3) / 4;
  const Push push{c4, a_table.slots - 1, p.a_count, p.a_capacity, p.b_count, p.b_capacity, p.new_total, p.u_count,
                  p.u_capacity, p.overflow};
  const uint32_t words = std::max({p.a_count, p.b_count, p.u_count, p.new_total, p.overflow}) + 1;
  const uint64_t bw = uint64_t(p.b_capacity) * 4;
  const vk::Arg a[] = {
      vk::in(a_coords, uint64_t(p.a_capacity) * 16),
      vk::in(a_feats, uint64_t(p.a_capacity) * c4 * 16),
      vk::in(a_table.keys, VoxelTable::key_bytes(a_table.slots)),
      vk::in(a_table.rows, VoxelTable::word_bytes(a_table.slots)),
      vk::in(b_coords, uint64_t(p.b_capacity) * 16),
      vk::in(b_feats, uint64_t(p.b_capacity) * c4 * 16),
      vk::inout(s.dest, bw),
      vk::inout(s.flags, bw),
      vk::in(s.prefix, bw),
      vk::inout(u_coords, uint64_t(p.u_capacity) * 16),
      vk::inout(u_feats, uint64_t(p.u_capacity) * c4 * 16),
      vk::inout(counts, uint64_t(words) * 4),
  };
  vk::View b_args = g.tensor("union b args", 12, vk::MemoryCategory::kActivations);
  vk::View a_args = g.tensor("union a args", 12, vk::MemoryCategory::kActivations);
  EP_RETURN_IF_ERROR(record_indirect_args(g, counts, p.b_count, 64, p.b_capacity, b_args));
  EP_RETURN_IF_ERROR(record_indirect_args(g, counts, p.a_count, 64, std::min(p.a_capacity, p.u_capacity), a_args));
  EP_RETURN_IF_ERROR(g.dispatch_indirect("sparse_union", {0}, a, &push, sizeof(push), b_args.tensor, b_args.offset));
  EP_RETURN_IF_ERROR(record_prefix_scan(g, p.b_capacity, s.flags, s.prefix, s.scan_blocks, counts, p.b_count, p.new_total));
  EP_RETURN_IF_ERROR(g.dispatch_indirect("sparse_union", {1}, a, &push, sizeof(push), b_args.tensor, b_args.offset));
  EP_RETURN_IF_ERROR(g.dispatch_indirect("sparse_union", {2}, a, &push, sizeof(push), a_args.tensor, a_args.offset));
  EP_RETURN_IF_ERROR(g.dispatch_indirect("sparse_union", {3}, a, &push, sizeof(push), b_args.tensor, b_args.offset));
  return g.dispatch("sparse_union", {4}, a, &push, sizeof(push), {1, 1, 1});
}

void sparse_union_reference(uint32_t channels, const std::vector<Coord>& a_coords, const std::vector<float>& a_feats,
                            const std::vector<Coord>& b_coords, const std::vector<float>& b_feats,
                            std::vector<Coord>* u_coords, std::vector<float>* u_feats) {
  *u_coords = a_coords;
  *u_feats = a_feats;
  std::map<Coord, size_t> rows;
  for (size_t r = 0; r < a_coords.size(); ++r) rows[a_coords[r]] = r;
  for (size_t i = 0; i < b_coords.size(); ++i) {
    auto it = rows.find(b_coords[i]);
    size_t d;
    if (it == rows.end()) {
      d = u_coords->size();
      u_coords->push_back(b_coords[i]);
      u_feats->resize(u_feats->size() + channels, 0.f);
      rows[b_coords[i]] = d;
    } else {
      d = it->second;
    }
    for (uint32_t c = 0; c < channels; ++c) (*u_feats)[d * channels + c] += b_feats[i * channels + c];
  }
}

}  // namespace ep::ops
