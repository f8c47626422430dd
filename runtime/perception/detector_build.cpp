// Detector::Impl::build: plans every buffer and records the command buffers once.
#include <algorithm>
#include <cmath>

#include "nets/sparse_layers.h"
#include "ops/preprocess.h"
#include "ops/voxel_hash.h"
#include "perception/box_decode.h"
#include "perception/detector_impl.h"
#include "perception/model_source.h"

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
  const bool continuous = mode == DetectionMode::kContinuous;
  const uint32_t N = cap.window_views;
  counts = g.tensor("counters", kCountWords * 4, vk::MemoryCategory::kState);

  // --- networks ---------------------------------------------------------------------------
  EP_ASSIGN_OR_RETURN(resnet_spec, nets::infer_resnet_spec(src));
  resnet_spec.height = resnet_spec.width = kInputSize;
  EP_ASSIGN_OR_RETURN(nets::ResNet r, nets::ResNet::load(g, store, src, resnet_spec));
  resnet = std::make_unique<nets::ResNet>(std::move(r));
  EP_ASSIGN_OR_RETURN(nets::MinkResNetSpec mspec, nets::infer_mink_resnet_spec(src));
  const uint32_t l0_capacity = continuous ? cap.voxels : std::min(cap.voxels, cap.scene_points);
  mspec.capacity = l0_capacity;
  mspec.level_capacity = nets::level_capacities(l0_capacity, voxel_size, cap.surface_m2);
  EP_ASSIGN_OR_RETURN(nets::MinkResNet m, nets::MinkResNet::load(g, store, src, mspec, slots));
  mink = std::make_unique<nets::MinkResNet>(std::move(m));

  // --- input point set (1 cm voxels) --------------------------------------------------------
  c_points = slots.take();
  c_new = slots.take();
  c_base = slots.take();
  c_overflow = slots.take();
  c_depth_chunks = slots.take();
  c_depth_valid = slots.take();
  c_zero = slots.take();
  l0.channels = 3;
  l0.capacity = l0_capacity;
  l0.stride = 1;
  l0.count_index = slots.take();
  l0.coords = g.tensor("voxel coords", uint64_t(l0_capacity) * 16, vk::MemoryCategory::kState);
  l0.feats = g.tensor("voxel feats", uint64_t(l0_capacity) * 16, vk::MemoryCategory::kState);
  const uint32_t per_answer_points = continuous ? cap.points_per_frame : cap.scene_points;
  l0.table = nets::make_voxel_table(g, "voxels", ops::voxel_table_slots(l0_capacity, per_answer_points),
                                    vk::MemoryCategory::kState);

  // --- fusion state per level ----------------------------------------------------------------
  const auto image_levels = resnet->output_shapes();
  for (int l = 0; l < 4; ++l) {
    FusionLevel& f = fusion[l];
    const nets::SparseTensor& sp = mink->outputs()[l];
    f.level.channels = image_levels[l].channels;
    f.level.map_h = image_levels[l].height;
    f.level.map_w = image_levels[l].width;
    f.level.capacity = sp.capacity;
    f.level.rows_count = sp.count_index;
    c_old_rows[l] = slots.take();
    f.level.old_rows_count = continuous ? c_old_rows[l] : c_zero;
    f.level.voxel_size = voxel_size;
    f.level.input_size = float(kInputSize);
    const uint32_t c4i = (f.level.channels + 3) / 4;
    f.sums = g.tensor("fusion sums", uint64_t(sp.capacity) * c4i * 16, vk::MemoryCategory::kState);
    f.views = g.tensor("fusion views", uint64_t(sp.capacity) * 4, vk::MemoryCategory::kState);
    for (uint32_t s = 0; s < N; ++s) f.slots.push_back(g.tensor("window slot", f.level.map_bytes(), vk::MemoryCategory::kState));
    const uint32_t fused_channels = ((sp.channels + 3) / 4) * 4 + c4i * 4;
    f.fused = g.tensor("fused", uint64_t(sp.capacity) * fused_channels * 4, vk::MemoryCategory::kActivations);
    f.fused_tensor = sp;
    f.fused_tensor.feats = f.fused;
    f.fused_tensor.channels = sp.channels + f.level.channels;
  }
  std::array<nets::SparseTensor, 4> fused_levels;
  for (int l = 0; l < 4; ++l) fused_levels[l] = fusion[l].fused_tensor;

  EP_ASSIGN_OR_RETURN(nets::HeadSpec hspec, nets::infer_head_spec(src));
  hspec.prune_budget = prune_budget;
  hspec.nms_pre = nms_pre;
  hspec.max_rows = cap.head_rows;
  EP_ASSIGN_OR_RETURN(nets::Fcaf3dHead h, nets::Fcaf3dHead::load(g, store, src, hspec, fused_levels, slots, opt.dump));
  head = std::make_unique<nets::Fcaf3dHead>(std::move(h));
  if (slots.size() > kCountWords) return Status(StatusCode::kInternal, "detector: too many device counters");

  // --- staging --------------------------------------------------------------------------
  const uint64_t image_bytes = uint64_t(kInputSize) * kInputSize * 3;
  image_words = g.tensor("image staging", image_bytes, vk::MemoryCategory::kStaging);
  view_params = g.tensor("view params", ops::view_params_bytes(N), vk::MemoryCategory::kStaging);
  frame_words = g.tensor("frame counters", 16, vk::MemoryCategory::kStaging);
  const uint32_t point_rows = std::max(cap.points_per_frame, continuous ? 0u : cap.scene_points);
  points_in = g.tensor("points staging", uint64_t(point_rows) * 16, vk::MemoryCategory::kStaging);
  depth_cfg.max_width = cap.depth_width;
  depth_cfg.max_height = cap.depth_height;
  depth_cfg.point_capacity = cap.points_per_frame;
  if (!opt.explicit_points) {
    depth_words = g.tensor("depth staging", ops::depth_points_depth_bytes(depth_cfg), vk::MemoryCategory::kStaging);
    depth_params = g.tensor("depth params", ops::depth_points_param_bytes(), vk::MemoryCategory::kStaging);
  }
  if (!continuous && !opt.explicit_points) {
    points_out = g.tensor("points read-back", ops::depth_points_output_bytes(depth_cfg), vk::MemoryCategory::kStaging);
  }
  nets::SetScratch set_scratch = nets::make_set_scratch(g, std::max(per_answer_points, l0_capacity));

  // --- recording ------------------------------------------------------------------------
  auto record_image = [&]() -> Expected<std::array<nets::FeatureMap, 4>> {
    g.begin_stage("image");
    ops::PreprocessParams pp;
    pp.height = pp.width = kInputSize;
    for (int i = 0; i < 3; ++i) pp.mean[i] = mean[i], pp.std[i] = std[i];
    vk::View input = g.tensor("image input", pp.out_floats() * 4, vk::MemoryCategory::kActivations);
    EP_RETURN_IF_ERROR(ops::record_preprocess(g, pp, image_words, input));
    return resnet->record(g, input);
  };
  auto record_device_points = [&](vk::View points) -> Status {
    g.begin_stage("points");
    if (opt.explicit_points) {
      g.copy(points_in, 0, points.tensor, points.offset, uint64_t(cap.points_per_frame) * 16);
      g.copy(frame_words, 0, counts, uint64_t(c_points) * 4, 4);
      return g.status();
    }
    ops::DepthPointsScratch ds{
        g.tensor("depth chunk counts", ops::DepthPointsScratch::chunk_bytes(depth_cfg), vk::MemoryCategory::kActivations),
        g.tensor("depth chunk prefix", ops::DepthPointsScratch::chunk_bytes(depth_cfg), vk::MemoryCategory::kActivations),
        g.tensor("depth scan blocks", ops::DepthPointsScratch::scan_block_bytes(depth_cfg), vk::MemoryCategory::kActivations)};
    return ops::record_depth_points(g, depth_cfg, depth_words, depth_params, ds, points, counts,
                                    {c_depth_chunks, c_depth_valid, c_points});
  };
  auto record_fusion = [&](const std::array<nets::FeatureMap, 4>* latest, bool evict) -> Status {
    g.begin_stage("fusion");
    for (int l = 0; l < 4; ++l) {
      FusionLevel& f = fusion[l];
      const nets::SparseTensor& sp = mink->outputs()[l];
      if (evict) {
        for (uint32_t s = 0; s < N; ++s) {
          EP_RETURN_IF_ERROR(ops::record_view_fusion(g, f.level, true, s, sp.coords, f.slots[s], f.sums, f.views,
                                                     view_params, counts));
        }
      }
      if (latest) {
        for (uint32_t s = 0; s < N; ++s) {
          EP_RETURN_IF_ERROR(ops::record_window_store(g, f.level.map_bytes(), s, (*latest)[l].view, f.slots[s], view_params));
        }
      }
      for (uint32_t s = 0; s < N; ++s) {
        EP_RETURN_IF_ERROR(ops::record_view_fusion(g, f.level, false, s, sp.coords, f.slots[s], f.sums, f.views,
                                                   view_params, counts));
      }
      EP_RETURN_IF_ERROR(ops::record_view_fusion_concat(g, f.level, ((sp.channels + 3) / 4) * 4, sp.feats, f.sums,
                                                        f.views, f.fused, counts));
      if (opt.dump) {
        f.dump_coords = g.tensor("dump sparse coords", uint64_t(sp.capacity) * 16, vk::MemoryCategory::kState);
        f.dump_sparse = g.tensor("dump sparse feats", ops::sparse_feature_bytes(sp.capacity, sp.channels), vk::MemoryCategory::kState);
        f.dump_fused = g.tensor("dump fused", g.tensor_bytes(f.fused.tensor), vk::MemoryCategory::kState);
        g.copy(sp.coords.tensor, sp.coords.offset, f.dump_coords, 0, uint64_t(sp.capacity) * 16);
        g.copy(sp.feats.tensor, sp.feats.offset, f.dump_sparse, 0, ops::sparse_feature_bytes(sp.capacity, sp.channels));
        g.copy(f.fused.tensor, f.fused.offset, f.dump_fused, 0, g.tensor_bytes(f.fused.tensor));
      }
    }
    return Status::ok();
  };
  auto record_backbone_head = [&](const std::array<nets::FeatureMap, 4>* latest, bool evict, vk::View points,
                                  uint32_t point_capacity) -> Status {
    g.begin_stage("voxelize");
    ops::VoxelizeParams vp;
    vp.voxel_size = voxel_size;
    vp.point_capacity = point_capacity;
    vp.row_capacity = l0.capacity;
    EP_RETURN_IF_ERROR(ops::record_voxelize(g, vp, points, l0.table, set_scratch.voxel, l0.coords, l0.feats, counts,
                                            {c_points, l0.count_index, c_new, c_base, c_overflow}));
    g.begin_stage("backbone3d");
    EP_RETURN_IF_ERROR(mink->record(g, l0, counts));
    EP_RETURN_IF_ERROR(record_fusion(latest, evict));
    g.begin_stage("head");
    EP_RETURN_IF_ERROR(head->record(g, fused_levels, counts));
    return g.status();
  };

  // Segment: start-up (empty persistent table).
  seg_init = 0;
  ops::record_voxel_table_clear(g, l0.table);
  if (continuous) {
    seg_frame = g.begin_segment("frame");
    EP_ASSIGN_OR_RETURN(auto latest, record_image());
    vk::View points = g.tensor("points", uint64_t(cap.points_per_frame) * 16, vk::MemoryCategory::kActivations);
    EP_RETURN_IF_ERROR(record_device_points(points));
    EP_RETURN_IF_ERROR(record_backbone_head(&latest, true, points, cap.points_per_frame));
    // The rows of this frame are the old rows of the next one.
    for (int l = 0; l < 4; ++l) g.copy(counts, uint64_t(mink->outputs()[l].count_index) * 4, counts, uint64_t(c_old_rows[l]) * 4, 4);
  } else {
    seg_view = g.begin_segment("view");
    EP_ASSIGN_OR_RETURN(auto latest, record_image());
    g.begin_stage("store");
    for (int l = 0; l < 4; ++l)
      for (uint32_t s = 0; s < N; ++s)
        EP_RETURN_IF_ERROR(ops::record_window_store(g, fusion[l].level.map_bytes(), s, latest[l].view, fusion[l].slots[s],
                                                    view_params));
    if (!opt.explicit_points) {
      EP_RETURN_IF_ERROR(record_device_points(points_out));
    }
    seg_answer = g.begin_segment("answer");
    g.begin_stage("points");
    vk::View points = g.tensor("scene points", uint64_t(cap.scene_points) * 16, vk::MemoryCategory::kActivations);
    g.copy(points_in, 0, points.tensor, points.offset, uint64_t(cap.scene_points) * 16);
    g.copy(frame_words, 0, counts, uint64_t(c_points) * 4, 4);
    // A fresh answer: empty voxel set and fusion sums.
    ops::record_voxel_table_clear(g, l0.table);
    g.fill(counts, uint64_t(l0.count_index) * 4, 4, 0);
    g.fill(counts, uint64_t(c_base) * 4, 4, 0);
    for (int l = 0; l < 4; ++l) {
      g.fill(fusion[l].sums, 0, g.tensor_bytes(fusion[l].sums), 0);
      g.fill(fusion[l].views, 0, g.tensor_bytes(fusion[l].views), 0);
    }
    EP_RETURN_IF_ERROR(record_backbone_head(nullptr, false, points, cap.scene_points));
  }

  EP_ASSIGN_OR_RETURN(graph, g.build());
  store.release();

  // --- host memory: one arena --------------------------------------------------------------
  const uint32_t P = nets::pred_row_floats(classes);
  const uint32_t max_candidates = 4 * nms_pre;
  if (cap.max_boxes == 0) cap.max_boxes = max_candidates * classes;
  nms_capacity = {max_candidates, classes, 250000};
  const size_t nms_bytes = rotated_nms_workspace_bytes(nms_capacity);
  size_t host = nms_bytes + 4096;
  host += size_t(kCountWords) * 4;
  host += 4 * (size_t(nms_pre) * (16 + P * 4 + 4 + 4 + 4) + 256);
  host += size_t(max_candidates) * (9 + classes + 2) * 4 + 1024;
  host += size_t(cap.max_boxes) * (9 * 4 + 4 + 4 + 4 + sizeof(DetectionBox)) + 1024;
  if (!continuous) host += size_t(cap.window_views) * cap.points_per_frame * 12 + 64;
  EP_ASSIGN_OR_RETURN(arena, HostArena::create(host + 65536));
  EP_ASSIGN_OR_RETURN(auto nms_mem, arena.allocate(nms_bytes, 64, "NMS workspace"));
  nms_memory = std::span<std::byte>(static_cast<std::byte*>(nms_mem), nms_bytes);
  EP_ASSIGN_OR_RETURN(counts_host, take<uint32_t>(arena, kCountWords, "counters"));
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
  if (!continuous) {
    EP_ASSIGN_OR_RETURN(host_points, take<float>(arena, size_t(cap.window_views) * cap.points_per_frame * 3, "view points"));
  }
  slot_params.assign(N + 1, ops::ViewSlotParams{});  // + the evicted view's entry
  slot_frame.assign(N, -1);

  // Start-up work: the empty voxel table; pipelines compile on first use, so run once now.
  EP_RETURN_IF_ERROR(graph->run(seg_init));
  return Status::ok();
}

}  // namespace ep::perception
