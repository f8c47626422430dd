// The dump of a top-down pass (nets/top_down.h) under `<name>_level{l}_...` (docs/dump-names.md):
// `_{up,union}_{coords,feats}`, `_prune_score`, `_keep`, `_coords`, `_out_feats`. Shared by the
// detection head's dump and the grounding neck's. A debugging path: it allocates.
#pragma once

#include <cstdint>
#include <span>
#include <string>

#include "embodied/core/status.h"
#include "embodied/nets/top_down.h"
#include "embodied/vk/graph.h"

namespace ep::perception {

Status write_top_down_dump(vk::Graph& g, std::span<const uint32_t> counts, const nets::TopDown& td, const std::string& name,
                           const std::string& dir);

}  // namespace ep::perception
