// Alignments the graph's placement and its binding checks share (graph_memory.cpp,
// graph_descriptors.cpp, graph.cpp).
#pragma once

#include <algorithm>
#include <cstdint>

#include "embodied/vk/context.h"

namespace ep::vk {

constexpr uint64_t kTensorAlignment = 256;  // >= minStorageBufferOffsetAlignment everywhere

// Texel-buffer views start at this alignment (vec4 / uvec4 texels: at least 16 bytes).
inline uint64_t texel_alignment(const DeviceLimits& l) { return std::max<uint64_t>(l.min_texel_offset_alignment, 16); }

}  // namespace ep::vk
