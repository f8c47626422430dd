#include "embodied/ops/row_carry.h"

#include <algorithm>
#include <map>

#include "embodied/ops/prefix_scan.h"

namespace ep::ops {

Status record_row_carry(vk::GraphBuilder& g, const RowCarryParams& p, vk::View coords, const VoxelTable& table,
                        vk::View state, vk::View words, const RowCarryBuffers& b, vk::View counts) {
  if (!p.capacity || !p.channels) return Status(StatusCode::kInvalidArgument, "row carry: empty shape");
  if (table.slots == 0 || (table.slots & (table.slots - 1))) {
    return Status(StatusCode::kInvalidArgument, "row carry: table slots must be a power of two");
  }
  const uint32_t c4 = (p.channels + 3) / 4;
  const uint32_t push[5] = {c4, p.capacity, table.slots - 1, p.rows_count, p.prev_count};
  const uint64_t rows16 = uint64_t(p.capacity) * 16, state_bytes = rows16 * c4, rows4 = uint64_t(p.capacity) * 4;
  const vk::Arg a[] = {
      vk::in(coords, rows16),
      vk::in(table.keys, VoxelTable::key_bytes(table.slots)),
      vk::in(table.rows, VoxelTable::word_bytes(table.slots)),
      vk::inout(b.prev_coords, rows16),
      vk::inout(state, state_bytes),
      vk::inout(words, rows4),
      vk::inout(b.scratch_state, state_bytes),
      vk::inout(b.scratch_words, rows4),
      vk::out(b.fresh, rows4),
      vk::inout(counts, uint64_t(std::max(p.rows_count, p.prev_count) + 1) * 4),
  };
  vk::View rows_args = g.tensor("row carry args", 12, vk::MemoryCategory::kActivations);
  vk::View prev_args = g.tensor("row carry previous args", 12, vk::MemoryCategory::kActivations);
  EP_RETURN_IF_ERROR(record_indirect_args(g, counts, p.rows_count, 64, p.capacity, rows_args));
  EP_RETURN_IF_ERROR(record_indirect_args(g, counts, p.prev_count, 64, p.capacity, prev_args));
  EP_RETURN_IF_ERROR(g.dispatch_indirect("row_carry", {0}, a, push, sizeof(push), rows_args.tensor, rows_args.offset));
  EP_RETURN_IF_ERROR(g.dispatch_indirect("row_carry", {1}, a, push, sizeof(push), prev_args.tensor, prev_args.offset));
  EP_RETURN_IF_ERROR(g.dispatch_indirect("row_carry", {2}, a, push, sizeof(push), rows_args.tensor, rows_args.offset));
  return g.dispatch("row_carry", {3}, a, push, sizeof(push), {1, 1, 1});
}

void row_carry_reference(uint32_t channels, const std::vector<Coord>& prev_coords, const std::vector<float>& prev_state,
                         const std::vector<uint32_t>& prev_words, const std::vector<Coord>& coords,
                         std::vector<float>* state, std::vector<uint32_t>* words, std::vector<uint32_t>* fresh) {
  std::map<Coord, size_t> before;
  for (size_t i = 0; i < prev_coords.size(); ++i) before[prev_coords[i]] = i;
  state->assign(coords.size() * channels, 0.f);
  words->assign(coords.size(), 0u);
  fresh->assign(coords.size(), 1u);
  for (size_t j = 0; j < coords.size(); ++j) {
    auto it = before.find(coords[j]);
    if (it == before.end()) continue;
    std::copy_n(prev_state.begin() + it->second * channels, channels, state->begin() + j * channels);
    (*words)[j] = prev_words[it->second];
    (*fresh)[j] = 0u;
  }
}

}  // namespace ep::ops
