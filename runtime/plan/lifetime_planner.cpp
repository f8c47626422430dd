#include "embodied/plan/lifetime_planner.h"

#include <algorithm>
#include <numeric>

namespace ep::plan {
namespace {
uint64_t align_up(uint64_t v, uint64_t a) { return (v + a - 1) / a * a; }
bool alive_together(const BufferRequest& a, const BufferRequest& b) {
  return a.first_use <= b.last_use && b.first_use <= a.last_use;
}
}  // namespace

Expected<ArenaPlan> plan_greedy_by_size(std::span<const BufferRequest> requests, uint64_t alignment) {
  if (alignment == 0 || (alignment & (alignment - 1)) != 0) {
    return Status(StatusCode::kInvalidArgument, "planner alignment must be a power of two");
  }
  ArenaPlan plan;
  plan.offsets.assign(requests.size(), 0);
  for (size_t i = 0; i < requests.size(); ++i) {
    if (requests[i].first_use > requests[i].last_use) {
      return Status::error(StatusCode::kInvalidArgument, "buffer %zu: first use %d after last use %d", i,
                           requests[i].first_use, requests[i].last_use);
    }
    plan.naive_bytes += align_up(requests[i].bytes, alignment);
  }
  std::vector<size_t> order(requests.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    if (requests[a].bytes != requests[b].bytes) return requests[a].bytes > requests[b].bytes;
    return requests[a].first_use < requests[b].first_use;
  });

  struct Interval {
    uint64_t begin, end;
  };
  std::vector<size_t> placed;
  std::vector<Interval> busy;
  for (size_t idx : order) {
    const BufferRequest& r = requests[idx];
    const uint64_t size = align_up(std::max<uint64_t>(r.bytes, 1), alignment);
    busy.clear();
    for (size_t p : placed) {
      if (alive_together(requests[p], r)) {
        busy.push_back({plan.offsets[p], plan.offsets[p] + align_up(std::max<uint64_t>(requests[p].bytes, 1), alignment)});
      }
    }
    std::sort(busy.begin(), busy.end(), [](const Interval& a, const Interval& b) { return a.begin < b.begin; });
    uint64_t candidate = 0;
    for (const Interval& iv : busy) {
      if (candidate + size <= iv.begin) break;
      candidate = std::max(candidate, iv.end);
    }
    plan.offsets[idx] = candidate;
    plan.arena_bytes = std::max(plan.arena_bytes, candidate + size);
    placed.push_back(idx);
  }
  return plan;
}

bool plan_is_valid(std::span<const BufferRequest> requests, const ArenaPlan& plan) {
  if (plan.offsets.size() != requests.size()) return false;
  for (size_t i = 0; i < requests.size(); ++i) {
    if (plan.offsets[i] + requests[i].bytes > plan.arena_bytes) return false;
    for (size_t j = i + 1; j < requests.size(); ++j) {
      if (!alive_together(requests[i], requests[j])) continue;
      const uint64_t a0 = plan.offsets[i], a1 = a0 + requests[i].bytes;
      const uint64_t b0 = plan.offsets[j], b1 = b0 + requests[j].bytes;
      if (requests[i].bytes && requests[j].bytes && a0 < b1 && b0 < a1) return false;
    }
  }
  return true;
}

}  // namespace ep::plan
