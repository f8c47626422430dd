#include "embodied/ops/compact_rows.h"

#include <algorithm>

#include "embodied/ops/prefix_scan.h"

namespace ep::ops {

Status record_compact_rows(vk::GraphBuilder& g, const CompactParams& p, vk::View keep, vk::View prefix,
                           vk::View scan_blocks, vk::View coords_in, vk::View feats_in, vk::View coords_out,
                           vk::View feats_out, vk::View source, vk::View counts) {
  if (!p.in_capacity || !p.out_capacity) return Status(StatusCode::kInvalidArgument, "compact rows: zero capacity");
  const uint32_t c4 = (p.channels + 3) / 4;
  const bool with_feats = c4 > 0;
  const bool with_source = source.valid();
  EP_RETURN_IF_ERROR(record_prefix_scan(g, p.in_capacity, keep, prefix, scan_blocks, counts, p.in_count, p.kept_total));
  vk::View args = g.tensor("compact args", 12, vk::MemoryCategory::kActivations);
  EP_RETURN_IF_ERROR(record_indirect_args(g, counts, p.in_count, 64, p.in_capacity, args));
  const uint32_t push[7] = {c4, p.in_count, p.in_capacity, p.kept_total, p.out_count, p.out_capacity, with_source ? 1u : 0u};
  const uint64_t cb = uint64_t(std::max({p.in_count, p.out_count, p.kept_total}) + 1) * 4;
  const uint64_t in_w = uint64_t(p.in_capacity) * 4;
  const vk::Arg a[] = {
      vk::in(keep, in_w),
      vk::in(prefix, in_w),
      vk::in(coords_in, uint64_t(p.in_capacity) * 16),
      with_feats ? vk::in(feats_in, uint64_t(p.in_capacity) * c4 * 16) : vk::in(coords_in, uint64_t(p.in_capacity) * 16),
      vk::out(coords_out, uint64_t(p.out_capacity) * 16),
      with_feats ? vk::out(feats_out, uint64_t(p.out_capacity) * c4 * 16) : vk::out(coords_out, uint64_t(p.out_capacity) * 16),
      with_source ? vk::out(source, uint64_t(p.out_capacity) * 4) : vk::out(coords_out, uint64_t(p.out_capacity) * 16),
      vk::inout(counts, cb),
  };
  EP_RETURN_IF_ERROR(g.dispatch_indirect("compact_rows", {0}, a, push, sizeof(push), args.tensor, args.offset));
  return g.dispatch("compact_rows", {1}, a, push, sizeof(push), {1, 1, 1});
}

}  // namespace ep::ops
