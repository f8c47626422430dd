// Detector::Impl::build: plans every buffer and records the command buffers once.
#include <algorithm>
#include <cmath>

#include "embodied/perception/box_decode.h"
#include "embodied/perception/detector_impl.h"
#include "embodied/perception/model_source.h"

namespace ep::perception {
namespace {

template <typename T>
Expected<std::span<T>> take(HostArena& a, size_t n, const char* what) {
  return a.allocate_array<T>(std::max<size_t>(n, 1), what);
}

}  // namespace

Status Detector::Impl::build(const model::ModelFile& model) {
  ModelTensorSource src(model);
  vk::GraphBuilder g(*ctx, *kernels);
  nets::WeightStore store;
  nets::CountSlots slots;
  EP_RETURN_IF_ERROR(scene.load(g, store, src, slots, scene_options));

  EP_ASSIGN_OR_RETURN(nets::HeadSpec hspec, nets::infer_head_spec(src));
  hspec.prune_budget = prune_budget;
  hspec.nms_pre = nms_pre;
  hspec.max_rows = cap.head_rows;
  EP_ASSIGN_OR_RETURN(nets::Fcaf3dHead h, nets::Fcaf3dHead::load(g, store, src, hspec, scene.fused(), slots, opt.dump));
  head = std::make_unique<nets::Fcaf3dHead>(std::move(h));
  if (slots.size() > kCountWords) return Status(StatusCode::kInternal, "detector: too many device counters");

  EP_RETURN_IF_ERROR(scene.record(g, [&]() -> Status {
    g.begin_stage("head");
    return head->record(g, scene.fused(), scene.counts());
  }));
  EP_ASSIGN_OR_RETURN(graph, g.build());
  store.release();

  // --- host memory: one arena --------------------------------------------------------------
  const uint32_t P = nets::pred_row_floats(classes);
  const uint32_t max_candidates = 4 * nms_pre;
  if (cap.max_boxes == 0) cap.max_boxes = max_candidates * classes;
  nms_capacity = {max_candidates, classes, 250000};
  const size_t nms_bytes = rotated_nms_workspace_bytes(nms_capacity);
  size_t host = nms_bytes + 4096 + scene.host_bytes();
  host += 4 * (size_t(nms_pre) * (16 + P * 4 + 4 + 4 + 4) + 256);
  host += size_t(max_candidates) * (9 + classes + 2) * 4 + 1024;
  host += size_t(cap.max_boxes) * (9 * 4 + 4 + 4 + 4 + sizeof(DetectionBox)) + 1024;
  EP_ASSIGN_OR_RETURN(arena, HostArena::create(host + 65536));
  EP_ASSIGN_OR_RETURN(auto nms_mem, arena.allocate(nms_bytes, 64, "NMS workspace"));
  nms_memory = std::span<std::byte>(static_cast<std::byte*>(nms_mem), nms_bytes);
  for (int l = 0; l < 4; ++l) {
    EP_ASSIGN_OR_RETURN(readback[l].coords, take<int32_t>(arena, size_t(nms_pre) * 4, "head coords"));
    EP_ASSIGN_OR_RETURN(readback[l].pred, take<float>(arena, size_t(nms_pre) * P, "head predictions"));
    EP_ASSIGN_OR_RETURN(readback[l].source, take<uint32_t>(arena, nms_pre, "head rows"));
    EP_ASSIGN_OR_RETURN(readback[l].order, take<uint32_t>(arena, nms_pre, "head order"));
    EP_ASSIGN_OR_RETURN(readback[l].key, take<float>(arena, nms_pre, "head keys"));
  }
  EP_ASSIGN_OR_RETURN(cand_boxes, take<float>(arena, size_t(max_candidates) * 9, "candidate boxes"));
  EP_ASSIGN_OR_RETURN(cand_scores, take<float>(arena, size_t(max_candidates) * classes, "candidate scores"));
  EP_ASSIGN_OR_RETURN(cand_level, take<uint32_t>(arena, max_candidates, "candidate levels"));
  EP_ASSIGN_OR_RETURN(cand_row, take<uint32_t>(arena, max_candidates, "candidate rows"));
  EP_ASSIGN_OR_RETURN(out_boxes, take<float>(arena, size_t(cap.max_boxes) * 9, "boxes"));
  EP_ASSIGN_OR_RETURN(out_scores, take<float>(arena, cap.max_boxes, "box scores"));
  EP_ASSIGN_OR_RETURN(out_labels, take<uint32_t>(arena, cap.max_boxes, "box labels"));
  EP_ASSIGN_OR_RETURN(out_candidates, take<uint32_t>(arena, cap.max_boxes, "box candidates"));
  EP_ASSIGN_OR_RETURN(boxes, take<DetectionBox>(arena, cap.max_boxes, "answer boxes"));
  // Start-up work (the scene's empty voxel table); pipelines compile on first use.
  return scene.attach(*graph, arena);
}

}  // namespace ep::perception
