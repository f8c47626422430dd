// OccupancyPredictor::Impl::build: plans every buffer and records the command buffers once (or,
// plan-only, computes the memory plan without allocating or reading weights).
#include <algorithm>
#include <cmath>

#include "embodied/nets/sparse_layers.h"
#include "embodied/ops/dense_grid.h"
#include "embodied/ops/voxel_hash.h"
#include "embodied/perception/occupancy_impl.h"

namespace ep::perception {
namespace {

template <typename T>
Expected<std::span<T>> take(HostArena& a, size_t n, const char* what) {
  return a.allocate_array<T>(std::max<size_t>(n, 1), what);
}

Expected<std::vector<double>> floats(const model::HyperTable& h, const char* key, size_t n) {
  EP_ASSIGN_OR_RETURN(std::vector<double> v, h.get_float_list(key));
  if (v.size() != n) return Status::error(StatusCode::kCorruptData, "hyper-parameter %s must have %zu values", key, n);
  return v;
}

}  // namespace

Expected<OccupancyRules> read_occupancy_rules(const model::HyperTable& h) {
  OccupancyRules r;
  EP_ASSIGN_OR_RETURN(auto range, floats(h, "grid.point_cloud_range", 6));
  EP_ASSIGN_OR_RETURN(auto prior, floats(h, "grid.prior_range", 6));
  EP_ASSIGN_OR_RETURN(auto origin, floats(h, "grid.origin", 3));
  EP_ASSIGN_OR_RETURN(auto n, h.get_int_list("grid.n_voxels"));
  if (n.size() != 3) return Status(StatusCode::kCorruptData, "grid.n_voxels must have 3 values");
  EP_ASSIGN_OR_RETURN(int64_t stride, h.get_int("sparse.voxel_stride"));
  EP_ASSIGN_OR_RETURN(auto voxel, floats(h, "sparse.voxel_size", 3));
  EP_ASSIGN_OR_RETURN(int64_t min_points, h.get_int("points.range_filter_min_points"));
  EP_ASSIGN_OR_RETURN(int64_t classes, h.get_int("num_classes"));
  for (int a = 0; a < 3; ++a) {
    if (n[a] < 1 || n[a] > 1024) return Status(StatusCode::kCorruptData, "grid.n_voxels out of range");
    r.grid.shape[a] = static_cast<uint32_t>(n[a]);
  }
  for (int i = 0; i < 6; ++i) r.range[i] = static_cast<float>(range[i]), r.prior[i] = prior[i];
  for (int a = 0; a < 3; ++a) {
    r.origin_shift[a] = origin[a];
    r.grid.origin[a] = static_cast<float>(range[a]);
  }
  r.grid.cell_size = static_cast<float>((prior[3] - prior[0]) / double(n[0]));
  // The three official sizes are the same float32 (0.0025); the voxelizer takes one.
  r.voxel = static_cast<float>(voxel[0]);
  if (static_cast<float>(voxel[1]) != r.voxel || static_cast<float>(voxel[2]) != r.voxel || !(r.voxel > 0)) {
    return Status(StatusCode::kUnsupported, "sparse.voxel_size: one size for the three axes is supported");
  }
  if (stride < 1 || stride > 1024) return Status(StatusCode::kCorruptData, "sparse.voxel_stride out of range");
  r.stride = static_cast<int32_t>(stride);
  r.min_points = static_cast<uint32_t>(std::max<int64_t>(0, min_points));
  r.classes = static_cast<uint32_t>(classes);
  if (h.find("mode.multiview.max_points")) {
    EP_ASSIGN_OR_RETURN(int64_t sp, h.get_int("mode.multiview.max_points"));
    if (sp > 0) r.scene_points = static_cast<uint32_t>(sp);
  }
  if (h.find("image.mean")) {
    EP_ASSIGN_OR_RETURN(auto m, floats(h, "image.mean", 3));
    EP_ASSIGN_OR_RETURN(auto s, floats(h, "image.std", 3));
    for (int i = 0; i < 3; ++i) r.mean[i] = float(m[i]), r.std[i] = float(s[i]);
  }
  return r;
}

std::vector<float> occupancy_cell_centres(const OccupancyRules& r) {
  const auto& n = r.grid.shape;
  std::vector<float> out(r.grid.cells() * 4, 0.f);
  auto centre = [&](int a, uint32_t i) {
    const double lo = r.prior[a], hi = r.prior[a + 3];
    return static_cast<float>(lo + (hi - lo) * (double(i) + 0.5) / double(n[a]) + r.origin_shift[a]);
  };
  for (uint32_t i = 0; i < n[0]; ++i)
    for (uint32_t j = 0; j < n[1]; ++j)
      for (uint32_t k = 0; k < n[2]; ++k) {
        float* c = &out[((uint64_t(i) * n[1] + j) * n[2] + k) * 4];
        c[0] = centre(0, i);
        c[1] = centre(1, j);
        c[2] = centre(2, k);
      }
  return out;
}

Status OccupancyPredictor::Impl::build(const nets::TensorSource& src, bool plan_only, vk::MemoryPlan* plan) {
  vk::GraphBuilder g(*ctx, *kernels);
  nets::WeightStore store(plan_only);
  nets::CountSlots slots;
  const bool continuous = mode == OccupancyMode::kContinuous;
  const uint32_t N = cap.window_views;
  const OccupancyGrid& grid = rules.grid;
  const uint64_t cells = grid.cells();
  counts = g.tensor("counters", kOccCountWords * 4, vk::MemoryCategory::kState);

  // --- networks ---------------------------------------------------------------------------
  EP_ASSIGN_OR_RETURN(nets::ResNetSpec rspec, nets::infer_resnet_spec(src));
  rspec.height = rspec.width = kOccInputSize;
  EP_ASSIGN_OR_RETURN(nets::ResNet r, nets::ResNet::load(g, store, src, rspec));
  resnet = std::make_unique<nets::ResNet>(std::move(r));
  EP_ASSIGN_OR_RETURN(nets::FpnP2 f, nets::FpnP2::load(g, store, src, resnet->output_shapes()));
  fpn = std::make_unique<nets::FpnP2>(std::move(f));
  const nets::FeatureMap p2 = fpn->output_shape();
  macs[0] = resnet->macs() + fpn->macs();
  weight_bytes[0] = store.bytes();

  EP_ASSIGN_OR_RETURN(nets::MinkResNetSpec mspec, nets::infer_mink_resnet_spec(src));
  const uint32_t l0_capacity = continuous ? cap.voxels : std::min(cap.voxels, cap.scene_points);
  mspec.capacity = l0_capacity;
  mspec.level_capacity = nets::level_capacities(l0_capacity, rules.voxel, cap.surface_m2);
  mspec.level_capacity[5] = static_cast<uint32_t>(std::min<uint64_t>(mspec.level_capacity[5], cells));
  EP_ASSIGN_OR_RETURN(nets::MinkResNet m, nets::MinkResNet::load(g, store, src, mspec, slots));
  mink = std::make_unique<nets::MinkResNet>(std::move(m));
  weight_bytes[1] = store.bytes() - weight_bytes[0];

  EP_ASSIGN_OR_RETURN(nets::ImVoxelNeckSpec nspec, nets::infer_imvoxel_neck_spec(src));
  nspec.x = grid.shape[0];
  nspec.y = grid.shape[1];
  nspec.z = grid.shape[2];
  nspec.fp16_weights = opt.fp16_weights;
  const nets::SparseTensor& v4 = mink->outputs()[3];
  if (nspec.in_channels != p2.channels + v4.channels) {
    return Status::error(StatusCode::kInvalidArgument, "neck input %u != image %u + points %u channels", nspec.in_channels,
                         p2.channels, v4.channels);
  }
  if (p2.channels % 4 || v4.channels % 4) return Status(StatusCode::kUnsupported, "occupancy: widths must be multiples of 4");
  EP_ASSIGN_OR_RETURN(nets::ImVoxelNeck nk, nets::ImVoxelNeck::load(g, store, src, nspec));
  neck = std::make_unique<nets::ImVoxelNeck>(std::move(nk));
  weight_bytes[2] = store.bytes() - weight_bytes[0] - weight_bytes[1];
  macs[2] = neck->macs();
  EP_ASSIGN_OR_RETURN(nets::OccupancyHead hd, nets::OccupancyHead::load(g, store, src, nspec.out_channels, grid.shape[0],
                                                                         grid.shape[1], grid.shape[2], opt.fp16_weights));
  head = std::make_unique<nets::OccupancyHead>(std::move(hd));
  weight_bytes[3] = store.bytes() - weight_bytes[0] - weight_bytes[1] - weight_bytes[2];
  macs[3] = head->macs();
  if (head->classes() != rules.classes) {
    return Status::error(StatusCode::kInvalidArgument, "occupancy head has %u classes, num_classes is %u", head->classes(),
                         rules.classes);
  }

  // --- point set (2.5 mm voxels, offset by the grid's min corner, clamped) -----------------
  const uint32_t insert_capacity = continuous ? cap.points_per_frame + rules.min_points
                                              : std::max(cap.scene_points, cap.points_per_frame);
  voxels.plan(g, slots, l0_capacity, insert_capacity);
  c_depth_chunks = slots.take();
  c_depth_valid = slots.take();
  c_zero = slots.take();
  c_cells = slots.take();
  if (slots.size() > kOccCountWords) return Status(StatusCode::kInternal, "occupancy: too many device counters");

  // --- the image volume's state --------------------------------------------------------------
  fusion.channels = p2.channels;
  fusion.map_h = p2.height;
  fusion.map_w = p2.width;
  fusion.capacity = static_cast<uint32_t>(cells);
  fusion.rows_count = c_cells;
  fusion.old_rows_count = continuous && !opt.recompute_image_volume ? c_cells : c_zero;
  fusion.input_size = float(kOccInputSize);
  fusion.centres = true;
  const std::vector<float> centre_data = occupancy_cell_centres(rules);
  centres = plan_only ? store.reserve(g, "grid centres", centre_data.size() * 4)
                      : store.add(g, "grid centres", centre_data);
  const uint32_t c4i = p2.channels / 4;
  sums = g.tensor("image volume sums", cells * c4i * 16, vk::MemoryCategory::kState);
  views = g.tensor("image volume counts", cells * 4, vk::MemoryCategory::kState);
  window_maps = g.tensor("view window", ops::view_window_bytes(fusion, N), vk::MemoryCategory::kState);

  // --- staging ------------------------------------------------------------------------------
  image.plan(g, kOccInputSize);
  view_params = g.tensor("view params", ops::view_params_bytes(N), vk::MemoryCategory::kStaging);
  frame_words = g.tensor("frame counters", 16, vk::MemoryCategory::kStaging);
  points_in = g.tensor("points staging", uint64_t(insert_capacity) * 16, vk::MemoryCategory::kStaging);
  labels_out = g.tensor("labels read-back", cells * 4, vk::MemoryCategory::kStaging);
  if (!opt.explicit_points) depth.plan(g, cap.depth_width, cap.depth_height, cap.points_per_frame, true);
  gate = FrameGate({cap.image_width, cap.image_height, cap.depth_width, cap.depth_height, cap.points_per_frame,
                    opt.explicit_points});
  if (opt.dump) {
    dumps.p2 = g.tensor("dump p2", p2.bytes(), vk::MemoryCategory::kState);
    dumps.image = g.tensor("dump image volume", ops::conv3d_volume_bytes(p2.channels, grid.shape[0], grid.shape[1], grid.shape[2]),
                           vk::MemoryCategory::kState);
    dumps.points = g.tensor("dump point volume", ops::conv3d_volume_bytes(v4.channels, grid.shape[0], grid.shape[1], grid.shape[2]),
                            vk::MemoryCategory::kState);
    dumps.input = g.tensor("dump neck input", neck->input_bytes(), vk::MemoryCategory::kState);
    dumps.out0 = g.tensor("dump neck out0", neck->output_bytes(), vk::MemoryCategory::kState);
    dumps.logits = g.tensor("dump logits", head->logits_bytes(), vk::MemoryCategory::kState);
    for (uint32_t i = 0; i < neck->levels(); ++i) {
      dumps.x[i] = g.tensor("dump neck x", neck->level_bytes(i), vk::MemoryCategory::kState);
      if (i + 1 < neck->levels()) {
        dumps.y[i] = g.tensor("dump neck y", neck->level_bytes(i), vk::MemoryCategory::kState);
        dumps.up[i + 1] = g.tensor("dump neck up", neck->level_bytes(i), vk::MemoryCategory::kState);
      }
    }
    for (int l = 0; l < 4; ++l) {
      const nets::SparseTensor& o = mink->outputs()[l];
      dumps.sparse_coords[l] = g.tensor("dump sparse coords", uint64_t(o.capacity) * 16, vk::MemoryCategory::kState);
      dumps.sparse_feats[l] = g.tensor("dump sparse feats", ops::sparse_feature_bytes(o.capacity, o.channels),
                                       vk::MemoryCategory::kState);
    }
  }

  // --- recording ----------------------------------------------------------------------------
  auto record_fusion_update = [&]() -> Status {
    return ops::record_view_fusion(g, fusion, N, centres, window_maps, sums, views, view_params, counts);
  };

  // Segment 0, start-up: the empty voxel set, the cell count, zero.
  seg_init = 0;
  voxels.record_clear_table(g);
  g.fill(counts, uint64_t(c_cells) * 4, 4, static_cast<uint32_t>(cells));
  g.fill(counts, uint64_t(c_zero) * 4, 4, 0);

  // Segment "view": P2 of the new view, its window slot (continuous: the volume update), points.
  seg_view = g.begin_segment("view");
  g.begin_stage("image");
  EP_ASSIGN_OR_RETURN(vk::View input, image.record(g, rules.mean, rules.std));
  EP_ASSIGN_OR_RETURN(auto levels, resnet->record(g, input));
  g.begin_stage("fpn");
  EP_ASSIGN_OR_RETURN(nets::FeatureMap latest, fpn->record(g, levels));
  if (opt.dump) g.copy(latest.view.tensor, latest.view.offset, dumps.p2, 0, p2.bytes());
  g.begin_stage("fusion");
  EP_RETURN_IF_ERROR(ops::record_window_store(g, fusion, N, latest.view, window_maps, view_params));
  if (continuous) {
    if (opt.recompute_image_volume) {
      g.fill(sums, 0, g.tensor_bytes(sums), 0);
      g.fill(views, 0, g.tensor_bytes(views), 0);
    }
    EP_RETURN_IF_ERROR(record_fusion_update());
  }
  if (!opt.explicit_points) {
    g.begin_stage("points");
    EP_RETURN_IF_ERROR(depth.record(g, depth.points_read_back(), counts, {c_depth_chunks, c_depth_valid, voxels.points_index()}));
  }

  // Segment "reset": an empty voxel set (multi-view answers; the end of the range fallback).
  seg_reset = g.begin_segment("reset");
  voxels.record_reset(g, counts);
  if (!continuous) {
    g.fill(sums, 0, g.tensor_bytes(sums), 0);
    g.fill(views, 0, g.tensor_bytes(views), 0);
  }

  // Segment "answer": insert the staged points, the sparse branch, the volume, neck and head.
  seg_answer = g.begin_segment("answer");
  g.begin_stage("voxelize");
  vk::View points = g.tensor("points", uint64_t(insert_capacity) * 16, vk::MemoryCategory::kActivations);
  g.copy(points_in, 0, points.tensor, points.offset, uint64_t(insert_capacity) * 16);
  g.copy(frame_words, 0, counts, uint64_t(voxels.points_index()) * 4, 4);
  ops::VoxelizeParams vp;
  vp.voxel_size = rules.voxel;
  vp.origin = {rules.range[0], rules.range[1], rules.range[2]};
  vp.clamp = true;
  vp.clamp_lo = {0, 0, 0};
  vp.clamp_hi = {int32_t(grid.shape[0]) * rules.stride - 1, int32_t(grid.shape[1]) * rules.stride - 1,
                 int32_t(grid.shape[2]) * rules.stride - 1};
  EP_RETURN_IF_ERROR(voxels.record_insert(g, vp, points, counts));
  g.begin_stage("backbone3d");
  EP_RETURN_IF_ERROR(mink->record(g, voxels.rows(), counts));
  if (opt.dump) {
    for (int l = 0; l < 4; ++l) {
      const nets::SparseTensor& o = mink->outputs()[l];
      g.copy(o.coords.tensor, o.coords.offset, dumps.sparse_coords[l], 0, uint64_t(o.capacity) * 16);
      g.copy(o.feats.tensor, o.feats.offset, dumps.sparse_feats[l], 0, ops::sparse_feature_bytes(o.capacity, o.channels));
    }
  }
  g.begin_stage("volume");
  if (!continuous) EP_RETURN_IF_ERROR(record_fusion_update());
  vk::View volume = g.tensor("neck input", neck->input_bytes(), vk::MemoryCategory::kActivations);
  EP_RETURN_IF_ERROR(ops::record_view_fusion_volume(g, fusion, sums, views, volume, counts));
  ops::DensifyParams dp;
  dp.channels = v4.channels;
  dp.capacity = v4.capacity;
  dp.rows_count = v4.count_index;
  dp.cell = rules.stride;
  dp.x = grid.shape[0];
  dp.y = grid.shape[1];
  dp.z = grid.shape[2];
  dp.channel_offset = p2.channels;
  EP_RETURN_IF_ERROR(ops::record_densify(g, dp, v4.coords, v4.feats, volume, counts));
  const uint64_t image_bytes = ops::conv3d_volume_bytes(p2.channels, grid.shape[0], grid.shape[1], grid.shape[2]);
  if (opt.dump) {
    g.copy(volume.tensor, volume.offset, dumps.input, 0, neck->input_bytes());
    g.copy(volume.tensor, volume.offset, dumps.image, 0, image_bytes);
    g.copy(volume.tensor, volume.offset + image_bytes, dumps.points, 0, neck->input_bytes() - image_bytes);
  }
  g.begin_stage("neck");
  vk::View out0 = g.tensor("neck out0", neck->output_bytes(), vk::MemoryCategory::kActivations);
  nets::NeckTaps taps;
  if (opt.dump) {
    for (int i = 0; i < 3; ++i) {
      if (dumps.x[i] != vk::kNoTensor) taps.x[i] = dumps.x[i];
      if (dumps.y[i] != vk::kNoTensor) taps.y[i] = dumps.y[i];
      if (dumps.up[i] != vk::kNoTensor) taps.up[i] = dumps.up[i];
    }
  }
  EP_RETURN_IF_ERROR(neck->record(g, volume, out0, opt.dump ? &taps : nullptr));
  g.begin_stage("head");
  vk::View logits = g.tensor("occupancy logits", head->logits_bytes(), vk::MemoryCategory::kActivations);
  vk::View labels_dev = g.tensor("labels", cells * 4, vk::MemoryCategory::kActivations);
  EP_RETURN_IF_ERROR(head->record(g, out0, logits, labels_dev));
  g.copy(labels_dev.tensor, labels_dev.offset, labels_out, 0, cells * 4);
  if (opt.dump) {
    g.copy(out0.tensor, out0.offset, dumps.out0, 0, neck->output_bytes());
    g.copy(logits.tensor, logits.offset, dumps.logits, 0, head->logits_bytes());
  }
  EP_RETURN_IF_ERROR(g.status());

  if (plan_only) {
    EP_ASSIGN_OR_RETURN(*plan, g.plan());
  } else {
    EP_ASSIGN_OR_RETURN(graph, g.build());
    store.release();
  }

  // --- host memory: one arena --------------------------------------------------------------
  size_t host = 4096 + size_t(kOccCountWords) * 4 + cells * 5 + size_t(rules.min_points + 1) * 12;
  if (!continuous) host += size_t(cap.window_views) * cap.points_per_frame * 12;
  host_planned = host + 65536;
  if (plan_only) return Status::ok();
  EP_ASSIGN_OR_RETURN(arena, HostArena::create(host_planned));
  EP_ASSIGN_OR_RETURN(counts_host, take<uint32_t>(arena, kOccCountWords, "counters"));
  EP_ASSIGN_OR_RETURN(labels_u32, take<uint32_t>(arena, cells, "labels (device words)"));
  EP_ASSIGN_OR_RETURN(labels, take<uint8_t>(arena, cells, "labels"));
  EP_ASSIGN_OR_RETURN(pending, take<float>(arena, size_t(rules.min_points) * 3, "fallback points"));
  if (!continuous) {
    EP_ASSIGN_OR_RETURN(host_points, take<float>(arena, size_t(cap.window_views) * cap.points_per_frame * 3, "view points"));
  }
  window.init(N);

  // Start-up work; pipelines compile on first use.
  EP_RETURN_IF_ERROR(graph->run(seg_init));
  return Status::ok();
}

}  // namespace ep::perception
