// `embodied bench --recompute-at K1,K2,...`: the official continuous mode recomputes everything
// after each frame: every image of frames 0..k-1 through the encoder and the whole network on all
// their points. Emulated with a multi-view answer over the first k frames: each view re-encoded
// (push), then one answer over all of their points (no scene sample cap) with the continuous
// pruning budget.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/drivers/source_factory.h"
#include "embodied/model/model_file.h"
#include "embodied/perception/detector.h"
#include "embodied/vk/context.h"
#include "embodied/vk/kernel_cache.h"
#include "tools/embodied/bench/bench_options.h"

namespace ep::cli {

struct RecomputeRow {
  uint32_t frames = 0;
  double total_ms = 0;       // views + answer
  double views_ms = 0;       // the k pushes: image encoder, window store, depth points
  double answer_ms = 0;      // voxelize, backbone, fusion, head, NMS
  double ours_ms = 0;        // our continuous frame k (0 when not run)
  std::vector<std::pair<std::string, double>> answer_stages;
  uint32_t points = 0, voxels = 0;
  size_t boxes = 0;
};

// One row per count of o.recompute_at, in increasing order; `cap` is the loop's capacities.
Expected<std::vector<RecomputeRow>> emulate_recompute(const BenchOptions& o, const drivers::SourceOptions& base,
                                                      vk::Context& ctx, vk::KernelCache& kernels,
                                                      const model::ModelFile& model, perception::DetectorCapacities cap);

}  // namespace ep::cli
