#include "embodied/ops/prefix_scan.h"

#include <algorithm>

namespace ep::ops {
namespace {
constexpr uint32_t kBlock = 1024;
struct ScanPush {
  uint32_t count_index, total_index, block_count, capacity;
};
uint32_t blocks_for(uint32_t capacity) { return (capacity + kBlock - 1) / kBlock; }
}  // namespace

uint64_t prefix_scan_scratch_bytes(uint32_t capacity) { return uint64_t(std::max(1u, blocks_for(capacity))) * 4; }

Status record_prefix_scan(vk::GraphBuilder& g, uint32_t capacity, vk::View values, vk::View out, vk::View scratch,
                          vk::View counts, uint32_t count_index, uint32_t total_index) {
  if (capacity == 0) return Status(StatusCode::kInvalidArgument, "prefix scan: zero capacity");
  const uint32_t nb = blocks_for(capacity);
  const ScanPush push{count_index, total_index, nb, capacity};
  const uint64_t bytes = uint64_t(capacity) * 4, sb = uint64_t(nb) * 4;
  const uint64_t cb = uint64_t(std::max(count_index, total_index) + 1) * 4;
  const vk::Arg pass0[] = {vk::in(values, bytes), vk::out(scratch, sb), vk::out(out, bytes), vk::in(counts, cb)};
  EP_RETURN_IF_ERROR(g.dispatch("prefix_scan", {0}, pass0, &push, sizeof(push), {nb, 1, 1}));
  const vk::Arg pass1[] = {vk::in(values, bytes), vk::inout(scratch, sb), vk::out(out, bytes), vk::inout(counts, cb)};
  EP_RETURN_IF_ERROR(g.dispatch("prefix_scan", {1}, pass1, &push, sizeof(push), {1, 1, 1}));
  const vk::Arg pass2[] = {vk::in(values, bytes), vk::in(scratch, sb), vk::out(out, bytes), vk::in(counts, cb)};
  return g.dispatch("prefix_scan", {2}, pass2, &push, sizeof(push), {nb, 1, 1});
}

Status record_indirect_args(vk::GraphBuilder& g, vk::View counts, uint32_t count_index, uint32_t items_per_group,
                            uint32_t capacity, vk::View args, uint32_t groups_z, uint32_t entries) {
  if (items_per_group == 0 || groups_z == 0) return Status(StatusCode::kInvalidArgument, "indirect args: zero group size");
  if (entries == 0) return Status(StatusCode::kInvalidArgument, "indirect args: zero entries");
  const uint32_t push[6] = {count_index, items_per_group, capacity, 65535, groups_z, entries};
  const vk::Arg a[] = {vk::in(counts, uint64_t(count_index + entries) * 4), vk::out(args, uint64_t(entries) * 12)};
  return g.dispatch("indirect_args", {}, a, push, sizeof(push), {(entries + 31) / 32, 1, 1});
}

void prefix_scan_reference(const uint32_t* values, uint32_t n, uint32_t* out, uint32_t* total) {
  uint32_t run = 0;
  for (uint32_t i = 0; i < n; ++i) {
    out[i] = run;
    run += values[i];
  }
  *total = run;
}

}  // namespace ep::ops
