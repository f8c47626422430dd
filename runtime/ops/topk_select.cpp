#include "embodied/ops/topk_select.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "embodied/ops/dispatch_grid.h"
#include "embodied/ops/prefix_scan.h"

namespace ep::ops {

Status record_topk_select(vk::GraphBuilder& g, const TopKParams& p, vk::View scores, const TopKScratch& s,
                          vk::View keep, vk::View counts) {
  if (!p.k || !p.capacity) return Status(StatusCode::kInvalidArgument, "top-k: k and capacity must be positive");
  const uint64_t words = uint64_t(p.capacity) * 4;
  const uint64_t cb = uint64_t(std::max(p.count_index, p.equal_total) + 1) * 4;
  vk::View hist = s.hist_state, state = s.hist_state.at(1024);
  vk::View args = g.tensor("top-k args", 12, vk::MemoryCategory::kActivations);
  EP_RETURN_IF_ERROR(record_indirect_args(g, counts, p.count_index, 64, p.capacity, args));
  auto run = [&](uint32_t mode, uint32_t shift, bool indirect) {
    const uint32_t push[4] = {p.count_index, p.capacity, p.k, shift};
    const vk::Arg a[] = {vk::in(scores, words), vk::inout(hist, 1024), vk::inout(state, 16),
                         vk::inout(s.equal, words), vk::in(s.equal_prefix, words), vk::out(keep, words),
                         vk::in(counts, cb)};
    if (indirect) return g.dispatch_indirect("topk_select", {mode}, a, push, sizeof(push), args.tensor, args.offset);
    return g.dispatch("topk_select", {mode}, a, push, sizeof(push), {mode == 0 ? 4u : 1u, 1, 1});
  };
  EP_RETURN_IF_ERROR(run(0, 0, false));
  for (uint32_t shift : {24u, 16u, 8u, 0u}) {
    EP_RETURN_IF_ERROR(run(1, shift, true));
    EP_RETURN_IF_ERROR(run(2, shift, false));
  }
  EP_RETURN_IF_ERROR(run(3, 0, true));
  EP_RETURN_IF_ERROR(record_prefix_scan(g, p.capacity, s.equal, s.equal_prefix, s.scan_blocks, counts, p.count_index,
                                        p.equal_total));
  return run(4, 0, true);
}

void topk_select_reference(const std::vector<float>& scores, uint32_t k, std::vector<uint32_t>* keep) {
  const size_t n = scores.size();
  keep->assign(n, n <= k ? 1u : 0u);
  if (n <= k) return;
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  auto key = [&](size_t i) { return std::isnan(scores[i]) ? -INFINITY : scores[i]; };
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return key(a) > key(b); });
  for (uint32_t i = 0; i < k; ++i) (*keep)[order[i]] = 1;
}

}  // namespace ep::ops
