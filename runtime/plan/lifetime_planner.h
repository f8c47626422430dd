// Placement of buffers with known lifetimes in one shared arena, greedy by size
// (the strategy of TFLite Micro's GreedyMemoryPlanner): the largest buffer is placed first, each
// next one at the lowest offset that does not overlap, in time and space, any buffer already
// placed. Lifetimes are closed intervals of op indices [first_use, last_use].
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "embodied/core/status.h"

namespace ep::plan {

struct BufferRequest {
  uint64_t bytes = 0;
  int first_use = 0;
  int last_use = 0;
};

struct ArenaPlan {
  std::vector<uint64_t> offsets;  // one per request, aligned
  uint64_t arena_bytes = 0;       // high-water mark of the placement
  uint64_t naive_bytes = 0;       // what one buffer each would need (for the footprint report)
};

Expected<ArenaPlan> plan_greedy_by_size(std::span<const BufferRequest> requests, uint64_t alignment);

// True when no two requests that are alive at the same time overlap in the arena.
bool plan_is_valid(std::span<const BufferRequest> requests, const ArenaPlan& plan);

}  // namespace ep::plan
