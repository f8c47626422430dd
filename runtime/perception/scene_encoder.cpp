// SceneEncoder: planning and recording of the shared front end, and its per-frame host work
// (checks, resize, parameter blocks). Nothing in the frame loop allocates.
#include "embodied/perception/scene_encoder.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "embodied/core/log.h"
#include "embodied/perception/dump_files.h"
#include "embodied/perception/model_source.h"
#include "embodied/perception/view_geometry.h"

namespace ep::perception {
namespace {

using Clock = LatencyClock;

}  // namespace

Status scene_options_from_model(const model::ModelFile& model, SceneOptions* o) {
  EP_ASSIGN_OR_RETURN(o->voxel_size, hyper_float_or(model, "voxel_size", 0.01f));
  if (model.hyper().find("image.mean")) {
    EP_ASSIGN_OR_RETURN(auto m, model.get_float_list("image.mean"));
    EP_ASSIGN_OR_RETURN(auto s, model.get_float_list("image.std"));
    if (m.size() != 3 || s.size() != 3) return Status(StatusCode::kCorruptData, "image.mean/std must have 3 values");
    for (int i = 0; i < 3; ++i) o->mean[i] = float(m[i]), o->std[i] = float(s[i]);
  }
  return Status::ok();
}

Status SceneEncoder::load(vk::GraphBuilder& g, nets::WeightStore& store, const nets::TensorSource& src,
                          nets::CountSlots& slots, const SceneOptions& options) {
  opt_ = options;
  const FrameCapacities& cap = opt_.cap;
  if (!cap.window_views || !cap.points_per_frame || !cap.voxels || !cap.image_width || !cap.image_height) {
    return Status(StatusCode::kInvalidArgument, "scene capacities must be positive");
  }
  const bool continuous = opt_.mode == DetectionMode::kContinuous;
  const uint32_t N = cap.window_views;
  counts_ = g.tensor("counters", kCountWords * 4, vk::MemoryCategory::kState);

  // --- networks ---------------------------------------------------------------------------
  EP_ASSIGN_OR_RETURN(resnet_spec_, nets::infer_resnet_spec(src));
  resnet_spec_.height = resnet_spec_.width = kInputSize;
  EP_ASSIGN_OR_RETURN(nets::ResNet r, nets::ResNet::load(g, store, src, resnet_spec_));
  resnet_ = std::make_unique<nets::ResNet>(std::move(r));
  EP_ASSIGN_OR_RETURN(nets::MinkResNetSpec mspec, nets::infer_mink_resnet_spec(src));
  const uint32_t l0_capacity = continuous ? cap.voxels : std::min(cap.voxels, cap.scene_points);
  mspec.capacity = l0_capacity;
  mspec.level_capacity = nets::level_capacities(l0_capacity, opt_.voxel_size, cap.surface_m2);
  mspec.persistent_outputs = continuous;
  EP_ASSIGN_OR_RETURN(nets::MinkResNet m, nets::MinkResNet::load(g, store, src, mspec, slots));
  mink_ = std::make_unique<nets::MinkResNet>(std::move(m));

  // --- input point set (1 cm voxels) --------------------------------------------------------
  const uint32_t per_answer_points = continuous ? cap.points_per_frame : cap.scene_points;
  voxels_.plan(g, slots, l0_capacity, per_answer_points);
  if (continuous) voxels_.plan_eviction(g, slots);
  const bool carry = continuous && !opt_.full_recompute;
  c_depth_chunks_ = slots.take();
  c_depth_valid_ = slots.take();
  c_zero_ = slots.take();

  // --- fusion state per level ----------------------------------------------------------------
  const auto image_levels = resnet_->output_shapes();
  for (int l = 0; l < 4; ++l) {
    FusionLevel& f = fusion_[l];
    const nets::SparseTensor& sp = mink_->outputs()[l];
    f.level.channels = image_levels[l].channels;
    f.level.map_h = image_levels[l].height;
    f.level.map_w = image_levels[l].width;
    f.level.capacity = sp.capacity;
    f.level.rows_count = sp.count_index;
    c_old_rows_[l] = slots.take();
    f.level.old_rows_count = carry ? c_old_rows_[l] : c_zero_;
    f.level.voxel_size = opt_.voxel_size;
    f.level.input_size = float(kInputSize);
    const uint32_t c4i = (f.level.channels + 3) / 4;
    f.sums = g.tensor("fusion sums", uint64_t(sp.capacity) * c4i * 16, vk::MemoryCategory::kState);
    f.views = g.tensor("fusion views", uint64_t(sp.capacity) * 4, vk::MemoryCategory::kState);
    f.window = g.tensor("view window", ops::view_window_bytes(f.level, N), vk::MemoryCategory::kState);
    if (carry) {
      f.carry.prev_coords = g.tensor("fusion previous coords", uint64_t(sp.capacity) * 16, vk::MemoryCategory::kState);
      f.carry.scratch_state = g.tensor("fusion carried sums", uint64_t(sp.capacity) * c4i * 16, vk::MemoryCategory::kActivations);
      f.carry.scratch_words = g.tensor("fusion carried views", uint64_t(sp.capacity) * 4, vk::MemoryCategory::kActivations);
      f.carry.fresh = g.tensor("fusion fresh rows", uint64_t(sp.capacity) * 4, vk::MemoryCategory::kActivations);
    }
    const uint32_t fused_channels = ((sp.channels + 3) / 4) * 4 + c4i * 4;
    f.fused = g.tensor("fused", uint64_t(sp.capacity) * fused_channels * 4, vk::MemoryCategory::kActivations);
    fused_levels_[l] = sp;
    fused_levels_[l].feats = f.fused;
    fused_levels_[l].channels = sp.channels + f.level.channels;
  }

  // --- staging --------------------------------------------------------------------------
  image_.plan(g, kInputSize);
  view_params_ = g.tensor("view params", ops::view_params_bytes(N), vk::MemoryCategory::kStaging);
  frame_words_ = g.tensor("frame counters", 16, vk::MemoryCategory::kStaging);
  const uint32_t point_rows = std::max(cap.points_per_frame, continuous ? 0u : cap.scene_points);
  points_in_ = g.tensor("points staging", uint64_t(point_rows) * 16, vk::MemoryCategory::kStaging);
  if (!opt_.explicit_points) depth_.plan(g, cap.depth_width, cap.depth_height, cap.points_per_frame, !continuous);
  gate_ = FrameGate({cap.image_width, cap.image_height, cap.depth_width, cap.depth_height, cap.points_per_frame,
                     opt_.explicit_points});
  return Status::ok();
}

Status SceneEncoder::record(vk::GraphBuilder& g, const std::function<Status()>& network) {
  const FrameCapacities& cap = opt_.cap;
  const bool continuous = opt_.mode == DetectionMode::kContinuous;
  const uint32_t N = cap.window_views;
  const uint32_t c_points = voxels_.points_index();
  auto record_image = [&]() -> Expected<std::array<nets::FeatureMap, 4>> {
    g.begin_stage("image");
    EP_ASSIGN_OR_RETURN(vk::View input, image_.record(g, opt_.mean, opt_.std));
    return resnet_->record(g, input);
  };
  auto record_device_points = [&](vk::View points) -> Status {
    g.begin_stage("points");
    if (opt_.explicit_points) {
      g.copy(points_in_, 0, points.tensor, points.offset, uint64_t(cap.points_per_frame) * 16);
      g.copy(frame_words_, 0, counts_, uint64_t(c_points) * 4, 4);
      return g.status();
    }
    return depth_.record(g, points, counts_, {c_depth_chunks_, c_depth_valid_, c_points});
  };
  // Continuous, incremental: the sums follow the level's rows (carried by coordinate: eviction
  // may reorder them), the new view is stored and added; on a frame whose view left the window
  // the old rows are rebuilt from the window's views; the fresh rows get every window view. Full
  // recompute: the sums are rebuilt from every window view. Multi-view: every view was stored
  // already. A constant number of dispatches per level, whatever the window length.
  auto record_fusion = [&](const std::array<nets::FeatureMap, 4>* latest) -> Status {
    g.begin_stage("fusion");
    for (int l = 0; l < 4; ++l) {
      FusionLevel& f = fusion_[l];
      const nets::SparseTensor& sp = mink_->outputs()[l];
      const bool carry = f.carry.fresh.valid();
      if (carry) {
        EP_RETURN_IF_ERROR(ops::record_row_carry(g, {f.level.channels, sp.capacity, sp.count_index, c_old_rows_[l]}, sp.coords,
                                                 sp.table, f.sums, f.views, f.carry, counts_));
      } else if (continuous) {
        g.fill(f.sums, 0, g.tensor_bytes(f.sums), 0);
        g.fill(f.views, 0, g.tensor_bytes(f.views), 0);
      }
      if (latest) EP_RETURN_IF_ERROR(ops::record_window_store(g, f.level, N, (*latest)[l].view, f.window, view_params_));
      EP_RETURN_IF_ERROR(ops::record_view_fusion(g, f.level, N, sp.coords, f.window, f.sums, f.views, view_params_, counts_,
                                                 carry ? f.carry.fresh : vk::View{}));
      EP_RETURN_IF_ERROR(ops::record_view_fusion_concat(g, f.level, ((sp.channels + 3) / 4) * 4, sp.feats, f.sums,
                                                        f.views, f.fused, counts_));
      if (opt_.dump) {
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
  auto record_voxelize = [&](vk::View points, uint32_t point_capacity) -> Status {
    g.begin_stage("voxelize");
    if (point_capacity != voxels_.inserts()) return Status(StatusCode::kInternal, "scene: points beyond the voxel set's plan");
    if (continuous) EP_RETURN_IF_ERROR(voxels_.record_evict(g, counts_));
    if (continuous && opt_.map_radius > 0.f) EP_RETURN_IF_ERROR(voxels_.record_cull(g, points, counts_));
    ops::VoxelizeParams vp;
    vp.voxel_size = opt_.voxel_size;
    return voxels_.record_insert(g, vp, points, counts_);
  };
  auto record_backbone = [&]() -> Status {
    g.begin_stage("backbone3d");
    return mink_->record(g, voxels_.rows(), counts_);
  };
  auto record_fused_network = [&](const std::array<nets::FeatureMap, 4>* latest) -> Status {
    EP_RETURN_IF_ERROR(record_fusion(latest));
    EP_RETURN_IF_ERROR(network());
    return g.status();
  };

  // Segment: start-up (empty persistent table).
  seg_init_ = 0;
  voxels_.record_clear_table(g);
  if (continuous) {
    // Three segments, run in order; the backbone's only when its input changed (push_frame):
    // its outputs are kept from frame to frame.
    seg_frame_ = g.begin_segment("frame");
    EP_ASSIGN_OR_RETURN(auto latest, record_image());
    vk::View points = g.tensor("points", uint64_t(cap.points_per_frame) * 16, vk::MemoryCategory::kActivations);
    EP_RETURN_IF_ERROR(record_device_points(points));
    EP_RETURN_IF_ERROR(record_voxelize(points, cap.points_per_frame));
    seg_backbone_ = g.begin_segment("backbone");
    EP_RETURN_IF_ERROR(record_backbone());
    seg_scene_ = g.begin_segment("scene");
    EP_RETURN_IF_ERROR(record_fused_network(&latest));
  } else {
    seg_view_ = g.begin_segment("view");
    EP_ASSIGN_OR_RETURN(auto latest, record_image());
    g.begin_stage("store");
    for (int l = 0; l < 4; ++l)
      EP_RETURN_IF_ERROR(ops::record_window_store(g, fusion_[l].level, N, latest[l].view, fusion_[l].window, view_params_));
    if (!opt_.explicit_points) {
      EP_RETURN_IF_ERROR(record_device_points(depth_.points_read_back()));
    }
    seg_answer_ = g.begin_segment("answer");
    g.begin_stage("points");
    vk::View points = g.tensor("scene points", uint64_t(cap.scene_points) * 16, vk::MemoryCategory::kActivations);
    g.copy(points_in_, 0, points.tensor, points.offset, uint64_t(cap.scene_points) * 16);
    g.copy(frame_words_, 0, counts_, uint64_t(c_points) * 4, 4);
    // A fresh answer: empty voxel set and fusion sums.
    voxels_.record_reset(g, counts_);
    for (int l = 0; l < 4; ++l) {
      g.fill(fusion_[l].sums, 0, g.tensor_bytes(fusion_[l].sums), 0);
      g.fill(fusion_[l].views, 0, g.tensor_bytes(fusion_[l].views), 0);
    }
    EP_RETURN_IF_ERROR(record_voxelize(points, cap.scene_points));
    EP_RETURN_IF_ERROR(record_backbone());
    EP_RETURN_IF_ERROR(record_fused_network(nullptr));
  }
  return g.status();
}

size_t SceneEncoder::host_bytes() const {
  size_t b = size_t(kCountWords) * 4 + 256;
  if (opt_.mode == DetectionMode::kMultiview) b += size_t(opt_.cap.window_views) * opt_.cap.points_per_frame * 12 + 256;
  return b;
}

Status SceneEncoder::attach(vk::Graph& graph, HostArena& arena) {
  graph_ = &graph;
  EP_ASSIGN_OR_RETURN(counts_host_, arena.allocate_array<uint32_t>(kCountWords, "counters"));
  std::fill(counts_host_.begin(), counts_host_.end(), 0u);
  if (opt_.mode == DetectionMode::kMultiview) {
    EP_ASSIGN_OR_RETURN(host_points_, arena.allocate_array<float>(size_t(opt_.cap.window_views) * opt_.cap.points_per_frame * 3,
                                                                 "view points"));
  }
  window_.init(opt_.cap.window_views);
  // Start-up work: the empty voxel table; pipelines compile on first use, so run once now.
  return graph_->run(seg_init_);
}

Status SceneEncoder::read_counts() { return graph_->read(counts_, counts_host_.data(), kCountWords * 4); }

void SceneEncoder::add_stage_timings() {
  if (opt_.mode != DetectionMode::kContinuous) return latency_.add_stage_timings(*graph_, seg_answer_);
  latency_.add_stage_timings(*graph_, seg_frame_);
  if (backbone_recomputed_) latency_.add_stage_timings(*graph_, seg_backbone_);
  latency_.add_stage_timings(*graph_, seg_scene_);
}

uint64_t SceneEncoder::backbone_rows() const {
  uint64_t n = 0;
  for (uint32_t i : mink_->set_count_indices()) n += counts_host_[i];
  return n;
}

Status SceneEncoder::prepare_frame(const FrameInput& f, PreparedFrame* p) const {
  EP_RETURN_IF_ERROR(gate_.check(f));
  if (!continuous()) EP_RETURN_IF_ERROR(window_.check_room());
  // The projection into the original colour image (the resize follows in the view's scale).
  auto proj = projection_matrix(f.cam2img, f.axis_align, f.cam2global);
  if (!proj) return proj.status().with_context("the camera's projection (intrinsics, axis alignment and pose)");
  p->projection = *proj;
  if (!opt_.explicit_points) EP_RETURN_IF_ERROR(depth_.encode(f, &p->depth));
  const auto m = ops::world_from_camera(f.axis_align, f.cam2global);
  p->camera = {float(m[3]), float(m[7]), float(m[11])};
  return Status::ok();
}

Status SceneEncoder::stage_frame(const FrameInput& f, const PreparedFrame& p, ViewWindow::Step step) {
  auto* words = static_cast<uint32_t*>(graph_->host_pointer(view_params_));
  if (!words) return Status(StatusCode::kInternal, "view staging is not host-visible");
  // Colour: the official cv2 INTER_LINEAR resize to 480x480, straight into the staging buffer.
  EP_RETURN_IF_ERROR(image_.write(*graph_, f));

  // Points: explicit (continuous: staged for this frame's segment; multiview keeps them on the
  // host for finish()), or the depth image with its parameter block.
  if (opt_.explicit_points && continuous()) {
    auto* pts = static_cast<float*>(graph_->host_pointer(points_in_));
    for (uint32_t i = 0; i < f.point_count; ++i) {
      pts[i * 4] = f.points[i * 3];
      pts[i * 4 + 1] = f.points[i * 3 + 1];
      pts[i * 4 + 2] = f.points[i * 3 + 2];
      pts[i * 4 + 3] = 0.f;
    }
    const uint32_t counts_words[4] = {f.point_count, 0, 0, 0};
    EP_RETURN_IF_ERROR(graph_->write(frame_words_, counts_words, sizeof(counts_words)));
  } else if (!opt_.explicit_points) {
    EP_RETURN_IF_ERROR(depth_.write(*graph_, f, p.depth));
  }

  // The rolling map's block: where the camera is.
  if (continuous()) EP_RETURN_IF_ERROR(voxels_.write_evict_frame(*graph_, p.camera, opt_.map_radius));

  // The view in the window.
  const uint32_t N = opt_.cap.window_views;
  window_.stage(std::span<uint32_t>(words, ops::view_params_bytes(N) / 4), step, p.projection, image_.scale_x(f),
                image_.scale_y(f), f.index);
  return Status::ok();
}

Status SceneEncoder::push_frame(const FrameInput& f) {
  const auto t0 = Clock::now();
  const bool continuous = opt_.mode == DetectionMode::kContinuous;
  // Every check comes before any write: a refused frame leaves the scene exactly as it was.
  PreparedFrame prepared;
  if (Status ok = prepare_frame(f, &prepared); !ok.is_ok()) {
    ++counters_.refused_frames;
    return ok.with_context("frame %lld refused", static_cast<long long>(f.index));
  }
  EP_RETURN_IF_ERROR(stage_frame(f, prepared, window_.next(continuous)));
  latency_.clear();
  latency_.add("host_input", ms_since(t0));
  gate_.accept(f);
  window_.advance();
  ++counters_.frames;
  const auto t1 = Clock::now();
  if (continuous) {
    // The backbone is a function of the voxel set alone: it runs when the set changed (voxels
    // new or evicted). Any change changes every row: the stem's instance norm takes its
    // statistics over all stride-2 rows.
    EP_RETURN_IF_ERROR(graph_->run(seg_frame_));
    EP_RETURN_IF_ERROR(read_counts());
    backbone_recomputed_ = opt_.full_recompute || !backbone_valid_ || counts_host_[voxels_.counters().new_total] > 0 ||
                           counts_host_[voxels_.evicted_index()] > 0;
    if (backbone_recomputed_) {
      EP_RETURN_IF_ERROR(graph_->run(seg_backbone_));
      backbone_valid_ = true;
      ++counters_.full_recomputes;
    }
    EP_RETURN_IF_ERROR(graph_->run(seg_scene_));
    add_latency("device", ms_since(t1));
    EP_RETURN_IF_ERROR(read_counts());
    counters_.voxels_evicted = counts_host_[voxels_.evicted_total_index()];
    answer_frame_ = f.index;
    answer_has_timestamp_ = f.has_timestamp;
    answer_timestamp_ = f.timestamp;
    if (!opt_.explicit_points && points() == 0) {
      ++counters_.frames_without_depth;
      EP_LOG_WARNING("frame %lld has no valid depth: its image is fused, it adds no points", static_cast<long long>(f.index));
    }
    return Status::ok();
  }
  EP_RETURN_IF_ERROR(graph_->run(seg_view_));
  add_latency("device", ms_since(t1));
  if (scene_points_given_) return Status::ok();  // the scene's own points replace the views'
  // Keep this view's points for the scene sample (explicit, or read back from the device).
  const float* src = f.points;
  uint32_t n = f.point_count;
  if (!opt_.explicit_points) {
    EP_RETURN_IF_ERROR(read_counts());
    n = points();
    if (!n) ++counters_.frames_without_depth;
    const auto* dev = static_cast<const float*>(graph_->host_pointer(depth_.points_read_back()));
    for (uint32_t i = 0; i < n && host_point_count_ < host_points_.size() / 3; ++i) {
      float* p = &host_points_[size_t(host_point_count_++) * 3];
      p[0] = dev[i * 4];
      p[1] = dev[i * 4 + 1];
      p[2] = dev[i * 4 + 2];
    }
    return Status::ok();
  }
  for (uint32_t i = 0; i < n && host_point_count_ < host_points_.size() / 3; ++i) {
    std::memcpy(&host_points_[size_t(host_point_count_++) * 3], src + size_t(i) * 3, 12);
  }
  return Status::ok();
}

Status SceneEncoder::finish() {
  if (opt_.mode != DetectionMode::kMultiview) return Status(StatusCode::kFailedPrecondition, "finish() is for multi-view mode");
  if (window_.views_pushed() == 0) return Status(StatusCode::kFailedPrecondition, "no views pushed");
  const auto t0 = Clock::now();
  // The scene sample: stride_sample(total, scene_points) over the views' points in order; or
  // the scene's given points, staged as they are by set_scene_points().
  const uint32_t n = host_point_count_, budget = opt_.cap.scene_points;
  const uint32_t kept = scene_points_given_ ? given_point_count_ : std::min(n, budget);
  auto* pts = static_cast<float*>(graph_->host_pointer(points_in_));
  for (uint32_t i = 0; i < kept && !scene_points_given_; ++i) {
    const uint64_t src = n <= budget ? i : (uint64_t(i) * n) / budget;
    pts[i * 4] = host_points_[src * 3];
    pts[i * 4 + 1] = host_points_[src * 3 + 1];
    pts[i * 4 + 2] = host_points_[src * 3 + 2];
    pts[i * 4 + 3] = 0.f;
  }
  const uint32_t words[4] = {kept, 0, 0, 0};
  EP_RETURN_IF_ERROR(graph_->write(frame_words_, words, sizeof(words)));
  latency_.clear();
  latency_.add("host_input", ms_since(t0));
  const auto t1 = Clock::now();
  EP_RETURN_IF_ERROR(graph_->run(seg_answer_));
  add_latency("device", ms_since(t1));
  EP_RETURN_IF_ERROR(read_counts());
  answer_frame_ = window_.last_frame();
  answer_has_timestamp_ = false;
  answer_timestamp_ = 0;
  // The next answer starts from an empty window and the views' own points.
  window_.reset();
  host_point_count_ = 0;
  scene_points_given_ = false;
  given_point_count_ = 0;
  return Status::ok();
}

Status SceneEncoder::set_scene_points(std::span<const float> xyz) {
  if (opt_.mode != DetectionMode::kMultiview) {
    return Status(StatusCode::kFailedPrecondition, "scene points are for multi-view mode (continuous takes each view's)");
  }
  if (xyz.size() % 3) return Status(StatusCode::kInvalidArgument, "scene points must be xyz rows");
  const size_t rows = xyz.size() / 3;
  if (rows > opt_.cap.scene_points) {
    return Status::error(StatusCode::kCapacityExceeded, "%zu given scene points exceed the multi-view capacity of %u points",
                         rows, opt_.cap.scene_points);
  }
  for (float v : xyz) {
    if (!std::isfinite(v)) return Status(StatusCode::kInvalidArgument, "a given scene point is not finite");
  }
  auto* pts = static_cast<float*>(graph_->host_pointer(points_in_));
  if (!pts) return Status(StatusCode::kInternal, "point staging is not host-visible");
  for (size_t i = 0; i < rows; ++i) {
    pts[i * 4] = xyz[i * 3];
    pts[i * 4 + 1] = xyz[i * 3 + 1];
    pts[i * 4 + 2] = xyz[i * 3 + 2];
    pts[i * 4 + 3] = 0.f;
  }
  scene_points_given_ = rows > 0;
  given_point_count_ = uint32_t(rows);
  return Status::ok();
}

// --- dumps ------------------------------------------------------------------------------------

Status SceneEncoder::write_dump(const std::string& dir) const {
  if (!opt_.dump) return Status(StatusCode::kFailedPrecondition, "created without dumps");
  EP_RETURN_IF_ERROR(make_dump_dir(dir));
  vk::Graph& g = *graph_;
  const std::span<const uint32_t> cnt = counts_host_;
  const std::string p = dir + "/";
  // Input voxels.
  const nets::SparseTensor& l0 = voxels_.rows();
  const uint32_t n0 = cnt[l0.count_index];
  EP_ASSIGN_OR_RETURN(auto ic, download_coords(g, l0.coords.tensor, n0));
  EP_RETURN_IF_ERROR(write_i32(p + "input_coords.npy", {n0, 3}, ic));
  EP_ASSIGN_OR_RETURN(auto ifs, download_rows(g, l0.feats.tensor, n0, 3));
  EP_RETURN_IF_ERROR(write_f32(p + "input_feats.npy", {n0, 3}, ifs));
  // Sparse levels and fusion.
  for (int l = 0; l < 4; ++l) {
    const FusionLevel& f = fusion_[l];
    const nets::SparseTensor& sp = mink_->outputs()[l];
    const uint32_t n = cnt[sp.count_index];
    const std::string L = std::to_string(l);
    EP_ASSIGN_OR_RETURN(auto c, download_coords(g, f.dump_coords, n));
    EP_RETURN_IF_ERROR(write_i32(p + "sparse_level" + L + "_coords.npy", {n, 3}, c));
    EP_ASSIGN_OR_RETURN(auto s, download_rows(g, f.dump_sparse, n, sp.channels));
    EP_RETURN_IF_ERROR(write_f32(p + "sparse_level" + L + "_feats.npy", {n, sp.channels}, s));
    EP_ASSIGN_OR_RETURN(auto sums, download_rows(g, f.sums, n, f.level.channels));
    std::vector<uint32_t> views(n);
    EP_RETURN_IF_ERROR(g.download(f.views, views.data(), uint64_t(n) * 4));
    std::vector<int32_t> count(n);
    for (uint32_t r = 0; r < n; ++r) {
      count[r] = int32_t(views[r]);
      for (uint32_t c2 = 0; c2 < f.level.channels; ++c2) {
        float& v = sums[size_t(r) * f.level.channels + c2];
        v = views[r] ? v / float(views[r]) : 0.f;
      }
    }
    EP_RETURN_IF_ERROR(write_f32(p + "image_level" + L + "_feats.npy", {n, f.level.channels}, sums));
    EP_RETURN_IF_ERROR(write_i32(p + "image_level" + L + "_count.npy", {n}, count));
    const uint32_t fc = ((sp.channels + 3) / 4) * 4 + f.level.channels;
    EP_ASSIGN_OR_RETURN(auto fused, download_rows(g, f.dump_fused, n, fc));
    EP_RETURN_IF_ERROR(write_f32(p + "fused_level" + L + "_feats.npy", {n, fc}, fused));
  }
  return Status::ok();
}

Expected<std::array<SceneEncoder::LevelRows, 4>> SceneEncoder::debug_fused_levels() const {
  if (!opt_.dump) return Status(StatusCode::kFailedPrecondition, "created without dumps");
  std::array<LevelRows, 4> out;
  for (int l = 0; l < 4; ++l) {
    const FusionLevel& f = fusion_[l];
    const nets::SparseTensor& sp = mink_->outputs()[l];
    const uint32_t n = counts_host_[sp.count_index];
    out[l].channels = ((sp.channels + 3) / 4) * 4 + f.level.channels;
    EP_ASSIGN_OR_RETURN(out[l].coords, download_coords(*graph_, f.dump_coords, n));
    EP_ASSIGN_OR_RETURN(out[l].feats, download_rows(*graph_, f.dump_fused, n, out[l].channels));
  }
  return out;
}

}  // namespace ep::perception
