// What the FCAF3D head and the top-down occupancy head share when they build their graphs.
#pragma once

#include <cstdint>
#include <string>

#include "embodied/vk/graph.h"

namespace ep::nets {

// A per-level checkpoint key: "<prefix>.<block><level><rest>" ("bbox_head.out_block_2.0.kernel").
inline std::string level_key(const std::string& prefix, const char* block, int level, const char* rest) {
  return prefix + "." + block + std::to_string(level) + rest;
}

// A tensor in the activation arena (its lifetime planned by the graph).
inline vk::View activation(vk::GraphBuilder& g, const char* name, uint64_t bytes) {
  return g.tensor(name, bytes, vk::MemoryCategory::kActivations);
}

}  // namespace ep::nets
