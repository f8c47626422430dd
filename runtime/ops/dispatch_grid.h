// Workgroup grids for 1-D work larger than one dimension's 65535-group limit.
#pragma once

#include <cstdint>

#include "embodied/vk/graph.h"

namespace ep::ops {

// Shaders index i = gid.x + gid.y * (num_groups.x * local_x); this folds the groups into 2-D.
inline vk::Groups grid_1d(uint64_t items, uint32_t local_x) {
  uint64_t groups = (items + local_x - 1) / local_x;
  if (groups == 0) groups = 1;
  if (groups <= 65535) return {static_cast<uint32_t>(groups), 1, 1};
  const uint32_t y = static_cast<uint32_t>((groups + 65534) / 65535);
  return {static_cast<uint32_t>((groups + y - 1) / y), y, 1};
}

}  // namespace ep::ops
