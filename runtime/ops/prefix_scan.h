// Device-side exclusive prefix sum over a uint32 array whose length is a device counter, plus
// the group-count helper for indirect dispatches. Both are the glue of the sparse pipeline:
// counts change every frame, the recorded command buffers do not.
#pragma once

#include <cstdint>

#include "embodied/core/status.h"
#include "embodied/vk/graph.h"

namespace ep::ops {

// Scratch one scan of `capacity` elements needs (the block totals).
uint64_t prefix_scan_scratch_bytes(uint32_t capacity);

// out[i] = sum(values[0..i)) for i < n = min(counts[count_index], capacity);
// counts[total_index] = sum(values[0..n)). `counts` is a uint32 array tensor.
Status record_prefix_scan(vk::GraphBuilder& g, uint32_t capacity, vk::View values, vk::View out, vk::View scratch,
                          vk::View counts, uint32_t count_index, uint32_t total_index);

// args (3 x uint32) = dispatch size for ceil(min(counts[count_index], capacity) / items_per_group)
// groups; the shader that consumes it must compute its item index as
// gid.x + gid.y * num_groups.x * local_size_x (see ops/dispatch_grid.h).
// `groups_z` is a fixed third dimension (e.g. output-channel blocks). With `entries` > 1, one
// dispatch writes `entries` consecutive argument triples (args holds 12 x entries bytes) from
// counts[count_index + e], e < entries, all with the same group size, capacity and groups_z.
Status record_indirect_args(vk::GraphBuilder& g, vk::View counts, uint32_t count_index, uint32_t items_per_group,
                            uint32_t capacity, vk::View args, uint32_t groups_z = 1, uint32_t entries = 1);

void prefix_scan_reference(const uint32_t* values, uint32_t n, uint32_t* out, uint32_t* total);

}  // namespace ep::ops
