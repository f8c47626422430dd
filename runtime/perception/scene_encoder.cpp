// SceneEncoder: planning and recording of the shared front end, and its per-frame host work
// (checks, resize, parameter blocks). Nothing in the frame loop allocates.
#include "embodied/perception/scene_encoder.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>

#include "embodied/core/log.h"
#include "embodied/io/npy.h"
#include "embodied/nets/sparse_layers.h"
#include "embodied/ops/image_resize.h"
#include "embodied/ops/preprocess.h"
#include "embodied/ops/voxel_hash.h"
#include "embodied/perception/frame_checks.h"
#include "embodied/perception/view_geometry.h"

namespace ep::perception {
namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

Expected<float> hyper_float(const model::ModelFile& m, const char* key, float fallback) {
  if (!m.hyper().find(key)) return fallback;
  EP_ASSIGN_OR_RETURN(double v, m.get_float(key));
  return static_cast<float>(v);
}

}  // namespace

Status scene_options_from_model(const model::ModelFile& model, SceneOptions* o) {
  EP_ASSIGN_OR_RETURN(o->voxel_size, hyper_float(model, "voxel_size", 0.01f));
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
  const DetectorCapacities& cap = opt_.cap;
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
  EP_ASSIGN_OR_RETURN(nets::MinkResNet m, nets::MinkResNet::load(g, store, src, mspec, slots));
  mink_ = std::make_unique<nets::MinkResNet>(std::move(m));

  // --- input point set (1 cm voxels) --------------------------------------------------------
  c_points_ = slots.take();
  c_new_ = slots.take();
  c_base_ = slots.take();
  c_overflow_ = slots.take();
  c_depth_chunks_ = slots.take();
  c_depth_valid_ = slots.take();
  c_zero_ = slots.take();
  l0_.channels = 3;
  l0_.capacity = l0_capacity;
  l0_.stride = 1;
  l0_.count_index = slots.take();
  l0_.coords = g.tensor("voxel coords", uint64_t(l0_capacity) * 16, vk::MemoryCategory::kState);
  l0_.feats = g.tensor("voxel feats", uint64_t(l0_capacity) * 16, vk::MemoryCategory::kState);
  const uint32_t per_answer_points = continuous ? cap.points_per_frame : cap.scene_points;
  l0_.table = nets::make_voxel_table(g, "voxels", ops::voxel_table_slots(l0_capacity, per_answer_points),
                                     vk::MemoryCategory::kState);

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
    f.level.old_rows_count = continuous ? c_old_rows_[l] : c_zero_;
    f.level.voxel_size = opt_.voxel_size;
    f.level.input_size = float(kInputSize);
    const uint32_t c4i = (f.level.channels + 3) / 4;
    f.sums = g.tensor("fusion sums", uint64_t(sp.capacity) * c4i * 16, vk::MemoryCategory::kState);
    f.views = g.tensor("fusion views", uint64_t(sp.capacity) * 4, vk::MemoryCategory::kState);
    for (uint32_t s = 0; s < N; ++s) f.slots.push_back(g.tensor("window slot", f.level.map_bytes(), vk::MemoryCategory::kState));
    const uint32_t fused_channels = ((sp.channels + 3) / 4) * 4 + c4i * 4;
    f.fused = g.tensor("fused", uint64_t(sp.capacity) * fused_channels * 4, vk::MemoryCategory::kActivations);
    fused_levels_[l] = sp;
    fused_levels_[l].feats = f.fused;
    fused_levels_[l].channels = sp.channels + f.level.channels;
  }

  // --- staging --------------------------------------------------------------------------
  const uint64_t image_bytes = uint64_t(kInputSize) * kInputSize * 3;
  image_words_ = g.tensor("image staging", image_bytes, vk::MemoryCategory::kStaging);
  view_params_ = g.tensor("view params", ops::view_params_bytes(N), vk::MemoryCategory::kStaging);
  frame_words_ = g.tensor("frame counters", 16, vk::MemoryCategory::kStaging);
  const uint32_t point_rows = std::max(cap.points_per_frame, continuous ? 0u : cap.scene_points);
  points_in_ = g.tensor("points staging", uint64_t(point_rows) * 16, vk::MemoryCategory::kStaging);
  depth_cfg_.max_width = cap.depth_width;
  depth_cfg_.max_height = cap.depth_height;
  depth_cfg_.point_capacity = cap.points_per_frame;
  if (!opt_.explicit_points) {
    depth_words_ = g.tensor("depth staging", ops::depth_points_depth_bytes(depth_cfg_), vk::MemoryCategory::kStaging);
    depth_params_ = g.tensor("depth params", ops::depth_points_param_bytes(), vk::MemoryCategory::kStaging);
  }
  if (!continuous && !opt_.explicit_points) {
    points_out_ = g.tensor("points read-back", ops::depth_points_output_bytes(depth_cfg_), vk::MemoryCategory::kStaging);
  }
  set_scratch_ = nets::make_set_scratch(g, std::max(per_answer_points, l0_capacity));
  return Status::ok();
}

Status SceneEncoder::record(vk::GraphBuilder& g, const std::function<Status()>& network) {
  const DetectorCapacities& cap = opt_.cap;
  const bool continuous = opt_.mode == DetectionMode::kContinuous;
  const uint32_t N = cap.window_views;
  auto record_image = [&]() -> Expected<std::array<nets::FeatureMap, 4>> {
    g.begin_stage("image");
    ops::PreprocessParams pp;
    pp.height = pp.width = kInputSize;
    for (int i = 0; i < 3; ++i) pp.mean[i] = opt_.mean[i], pp.std[i] = opt_.std[i];
    vk::View input = g.tensor("image input", pp.out_floats() * 4, vk::MemoryCategory::kActivations);
    EP_RETURN_IF_ERROR(ops::record_preprocess(g, pp, image_words_, input));
    return resnet_->record(g, input);
  };
  auto record_device_points = [&](vk::View points) -> Status {
    g.begin_stage("points");
    if (opt_.explicit_points) {
      g.copy(points_in_, 0, points.tensor, points.offset, uint64_t(cap.points_per_frame) * 16);
      g.copy(frame_words_, 0, counts_, uint64_t(c_points_) * 4, 4);
      return g.status();
    }
    ops::DepthPointsScratch ds{
        g.tensor("depth chunk counts", ops::DepthPointsScratch::chunk_bytes(depth_cfg_), vk::MemoryCategory::kActivations),
        g.tensor("depth chunk prefix", ops::DepthPointsScratch::chunk_bytes(depth_cfg_), vk::MemoryCategory::kActivations),
        g.tensor("depth scan blocks", ops::DepthPointsScratch::scan_block_bytes(depth_cfg_), vk::MemoryCategory::kActivations)};
    return ops::record_depth_points(g, depth_cfg_, depth_words_, depth_params_, ds, points, counts_,
                                    {c_depth_chunks_, c_depth_valid_, c_points_});
  };
  auto record_fusion = [&](const std::array<nets::FeatureMap, 4>* latest, bool evict) -> Status {
    g.begin_stage("fusion");
    for (int l = 0; l < 4; ++l) {
      FusionLevel& f = fusion_[l];
      const nets::SparseTensor& sp = mink_->outputs()[l];
      if (evict) {
        for (uint32_t s = 0; s < N; ++s) {
          EP_RETURN_IF_ERROR(ops::record_view_fusion(g, f.level, true, s, sp.coords, f.slots[s], f.sums, f.views,
                                                     view_params_, counts_));
        }
      }
      if (latest) {
        for (uint32_t s = 0; s < N; ++s) {
          EP_RETURN_IF_ERROR(ops::record_window_store(g, f.level.map_bytes(), s, (*latest)[l].view, f.slots[s], view_params_));
        }
      }
      for (uint32_t s = 0; s < N; ++s) {
        EP_RETURN_IF_ERROR(ops::record_view_fusion(g, f.level, false, s, sp.coords, f.slots[s], f.sums, f.views,
                                                   view_params_, counts_));
      }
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
  auto record_backbone_network = [&](const std::array<nets::FeatureMap, 4>* latest, bool evict, vk::View points,
                                     uint32_t point_capacity) -> Status {
    g.begin_stage("voxelize");
    ops::VoxelizeParams vp;
    vp.voxel_size = opt_.voxel_size;
    vp.point_capacity = point_capacity;
    vp.row_capacity = l0_.capacity;
    EP_RETURN_IF_ERROR(ops::record_voxelize(g, vp, points, l0_.table, set_scratch_.voxel, l0_.coords, l0_.feats, counts_,
                                            {c_points_, l0_.count_index, c_new_, c_base_, c_overflow_}));
    g.begin_stage("backbone3d");
    EP_RETURN_IF_ERROR(mink_->record(g, l0_, counts_));
    EP_RETURN_IF_ERROR(record_fusion(latest, evict));
    EP_RETURN_IF_ERROR(network());
    return g.status();
  };

  // Segment: start-up (empty persistent table).
  seg_init_ = 0;
  ops::record_voxel_table_clear(g, l0_.table);
  if (continuous) {
    seg_frame_ = g.begin_segment("frame");
    EP_ASSIGN_OR_RETURN(auto latest, record_image());
    vk::View points = g.tensor("points", uint64_t(cap.points_per_frame) * 16, vk::MemoryCategory::kActivations);
    EP_RETURN_IF_ERROR(record_device_points(points));
    EP_RETURN_IF_ERROR(record_backbone_network(&latest, true, points, cap.points_per_frame));
    // The rows of this frame are the old rows of the next one.
    for (int l = 0; l < 4; ++l) {
      g.copy(counts_, uint64_t(mink_->outputs()[l].count_index) * 4, counts_, uint64_t(c_old_rows_[l]) * 4, 4);
    }
  } else {
    seg_view_ = g.begin_segment("view");
    EP_ASSIGN_OR_RETURN(auto latest, record_image());
    g.begin_stage("store");
    for (int l = 0; l < 4; ++l)
      for (uint32_t s = 0; s < N; ++s)
        EP_RETURN_IF_ERROR(ops::record_window_store(g, fusion_[l].level.map_bytes(), s, latest[l].view, fusion_[l].slots[s],
                                                    view_params_));
    if (!opt_.explicit_points) {
      EP_RETURN_IF_ERROR(record_device_points(points_out_));
    }
    seg_answer_ = g.begin_segment("answer");
    g.begin_stage("points");
    vk::View points = g.tensor("scene points", uint64_t(cap.scene_points) * 16, vk::MemoryCategory::kActivations);
    g.copy(points_in_, 0, points.tensor, points.offset, uint64_t(cap.scene_points) * 16);
    g.copy(frame_words_, 0, counts_, uint64_t(c_points_) * 4, 4);
    // A fresh answer: empty voxel set and fusion sums.
    ops::record_voxel_table_clear(g, l0_.table);
    g.fill(counts_, uint64_t(l0_.count_index) * 4, 4, 0);
    g.fill(counts_, uint64_t(c_base_) * 4, 4, 0);
    for (int l = 0; l < 4; ++l) {
      g.fill(fusion_[l].sums, 0, g.tensor_bytes(fusion_[l].sums), 0);
      g.fill(fusion_[l].views, 0, g.tensor_bytes(fusion_[l].views), 0);
    }
    EP_RETURN_IF_ERROR(record_backbone_network(nullptr, false, points, cap.scene_points));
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
  slot_params_.assign(opt_.cap.window_views + 1, ops::ViewSlotParams{});  // + the evicted view's entry
  slot_frame_.assign(opt_.cap.window_views, -1);
  // Start-up work: the empty voxel table; pipelines compile on first use, so run once now.
  return graph_->run(seg_init_);
}

Status SceneEncoder::read_counts() { return graph_->read(counts_, counts_host_.data(), kCountWords * 4); }

void SceneEncoder::add_stage_timings() {
  // The stages of the segment that made the answer (other segments' timings are older runs).
  const uint32_t seg = opt_.mode == DetectionMode::kContinuous ? seg_frame_ : seg_answer_;
  for (const vk::StageTiming& t : graph_->timings()) {
    if (t.segment == seg && t.gpu_ms > 0) add_latency(t.name.c_str(), t.gpu_ms);
  }
}

Status SceneEncoder::prepare_frame(const FrameInput& f, PreparedFrame* p) const {
  const DetectorCapacities& cap = opt_.cap;
  EP_RETURN_IF_ERROR(check_frame_input(f, {cap.image_width, cap.image_height, cap.depth_width, cap.depth_height,
                                           cap.points_per_frame, opt_.explicit_points}));
  if (f.has_timestamp && have_timestamp_ && f.timestamp < last_timestamp_) {
    return Status::error(StatusCode::kInvalidArgument, "timestamp %.6f goes back (last %.6f)", f.timestamp, last_timestamp_);
  }
  if (!continuous() && views_pushed_ >= opt_.cap.window_views) {
    return Status::error(StatusCode::kCapacityExceeded, "more than %u views for one multi-view answer", opt_.cap.window_views);
  }
  // The projection into the original colour image (the resize follows in the view's scale).
  auto proj = projection_matrix(f.cam2img, f.axis_align, f.cam2global);
  if (!proj) return proj.status().with_context("the camera's projection (intrinsics, axis alignment and pose)");
  p->projection = *proj;
  if (!opt_.explicit_points) {
    ops::DepthFrame df;
    df.width = f.depth_width;
    df.height = f.depth_height;
    df.fx = f.depth_cam2img[0];
    df.fy = f.depth_cam2img[5];
    df.cx = f.depth_cam2img[2];
    df.cy = f.depth_cam2img[6];
    df.world_from_camera = ops::world_from_camera(f.axis_align, f.cam2global);
    df.depth_shift = f.depth_shift;
    df.invalid_raw = f.invalid_depth;
    df.budget = opt_.cap.points_per_frame;
    EP_RETURN_IF_ERROR(ops::encode_depth_frame(depth_cfg_, df, &p->depth));
  }
  return Status::ok();
}

Status SceneEncoder::stage_frame(const FrameInput& f, const PreparedFrame& p, uint32_t slot, uint32_t evict) {
  // Colour: the official cv2 INTER_LINEAR resize to 480x480, straight into the staging buffer.
  auto* img = static_cast<uint8_t*>(graph_->host_pointer(image_words_));
  auto* words = static_cast<uint32_t*>(graph_->host_pointer(view_params_));
  if (!img || !words) return Status(StatusCode::kInternal, "image or view staging is not host-visible");
  EP_RETURN_IF_ERROR(ops::resize_bgr8({f.bgr, f.width, f.height, f.stride}, {img, kInputSize, kInputSize, kInputSize * 3}));

  // Points: explicit, or the depth image with its parameter block.
  if (opt_.explicit_points) {
    auto* pts = static_cast<float*>(graph_->host_pointer(points_in_));
    for (uint32_t i = 0; i < f.point_count; ++i) {
      pts[i * 4] = f.points[i * 3];
      pts[i * 4 + 1] = f.points[i * 3 + 1];
      pts[i * 4 + 2] = f.points[i * 3 + 2];
      pts[i * 4 + 3] = 0.f;
    }
    const uint32_t counts_words[4] = {f.point_count, 0, 0, 0};
    EP_RETURN_IF_ERROR(graph_->write(frame_words_, counts_words, sizeof(counts_words)));
  } else {
    EP_RETURN_IF_ERROR(graph_->write(depth_params_, &p.depth, sizeof(p.depth)));
    EP_RETURN_IF_ERROR(graph_->write(depth_words_, f.depth, uint64_t(f.depth_width) * f.depth_height * 2));
  }

  // The view in the window. The evicted view's parameters move to the extra entry: its
  // subtraction still needs them.
  const uint32_t N = opt_.cap.window_views;
  if (evict != ops::kNoSlot) slot_params_[N] = slot_params_[evict];
  ops::ViewSlotParams& sp = slot_params_[slot];
  sp.active = true;
  sp.projection = p.projection;
  sp.scale_x = float(kInputSize) / float(f.width);
  sp.scale_y = float(kInputSize) / float(f.height);
  slot_frame_[slot] = f.index;
  std::span<uint32_t> params(words, ops::view_params_bytes(N) / 4);
  ops::write_view_params_header(params, slot, evict, evict != ops::kNoSlot ? N : ops::kNoSlot);
  for (uint32_t s = 0; s <= N; ++s) ops::write_view_params_slot(params, s, slot_params_[s]);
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
  const uint32_t N = opt_.cap.window_views;
  const uint32_t slot = views_pushed_ % N;
  const uint32_t evict = (continuous && views_pushed_ >= N) ? slot : ops::kNoSlot;
  EP_RETURN_IF_ERROR(stage_frame(f, prepared, slot, evict));
  clear_latency();
  add_latency("host_input", ms_since(t0));
  if (f.has_timestamp) {
    have_timestamp_ = true;
    last_timestamp_ = f.timestamp;
  }
  ++views_pushed_;
  ++counters_.frames;
  const auto t1 = Clock::now();
  if (continuous) {
    EP_RETURN_IF_ERROR(graph_->run(seg_frame_));
    add_latency("device", ms_since(t1));
    EP_RETURN_IF_ERROR(read_counts());
    answer_frame_ = f.index;
    answer_has_timestamp_ = f.has_timestamp;
    answer_timestamp_ = f.timestamp;
    if (!opt_.explicit_points && counts_host_[c_points_] == 0) {
      ++counters_.frames_without_depth;
      EP_LOG_WARNING("frame %lld has no valid depth: its image is fused, it adds no points", static_cast<long long>(f.index));
    }
    return Status::ok();
  }
  EP_RETURN_IF_ERROR(graph_->run(seg_view_));
  add_latency("device", ms_since(t1));
  // Keep this view's points for the scene sample (explicit, or read back from the device).
  const float* src = f.points;
  uint32_t n = f.point_count;
  if (!opt_.explicit_points) {
    EP_RETURN_IF_ERROR(read_counts());
    n = counts_host_[c_points_];
    if (!n) ++counters_.frames_without_depth;
    const auto* dev = static_cast<const float*>(graph_->host_pointer(points_out_));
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
  if (views_pushed_ == 0) return Status(StatusCode::kFailedPrecondition, "no views pushed");
  const auto t0 = Clock::now();
  // The scene sample: stride_sample(total, scene_points) over the views' points in order.
  const uint32_t n = host_point_count_, budget = opt_.cap.scene_points;
  const uint32_t kept = std::min(n, budget);
  auto* pts = static_cast<float*>(graph_->host_pointer(points_in_));
  for (uint32_t i = 0; i < kept; ++i) {
    const uint64_t src = n <= budget ? i : (uint64_t(i) * n) / budget;
    pts[i * 4] = host_points_[src * 3];
    pts[i * 4 + 1] = host_points_[src * 3 + 1];
    pts[i * 4 + 2] = host_points_[src * 3 + 2];
    pts[i * 4 + 3] = 0.f;
  }
  const uint32_t words[4] = {kept, 0, 0, 0};
  EP_RETURN_IF_ERROR(graph_->write(frame_words_, words, sizeof(words)));
  clear_latency();
  add_latency("host_input", ms_since(t0));
  const auto t1 = Clock::now();
  EP_RETURN_IF_ERROR(graph_->run(seg_answer_));
  add_latency("device", ms_since(t1));
  EP_RETURN_IF_ERROR(read_counts());
  answer_frame_ = slot_frame_[(views_pushed_ - 1) % opt_.cap.window_views];
  answer_has_timestamp_ = false;
  answer_timestamp_ = 0;
  // The next answer starts from an empty window.
  views_pushed_ = 0;
  host_point_count_ = 0;
  for (auto& s : slot_params_) s.active = false;
  return Status::ok();
}

// --- dumps ------------------------------------------------------------------------------------

namespace {

Status write_f32(const std::string& path, std::vector<uint64_t> shape, const std::vector<float>& v) {
  return io::write_npy(path, io::NpyType::kFloat32, shape, v.data());
}
Status write_i32(const std::string& path, std::vector<uint64_t> shape, const std::vector<int32_t>& v) {
  return io::write_npy(path, io::NpyType::kInt32, shape, v.data());
}

}  // namespace

Expected<std::vector<int32_t>> download_coords(vk::Graph& g, vk::TensorId t, uint32_t rows, uint64_t first_row) {
  std::vector<int32_t> c4(size_t(rows) * 4), c3(size_t(rows) * 3);
  EP_RETURN_IF_ERROR(g.download(t, c4.data(), c4.size() * 4, first_row * 16));
  for (uint32_t r = 0; r < rows; ++r)
    for (int a = 0; a < 3; ++a) c3[r * 3 + a] = c4[r * 4 + a];
  return c3;
}

Expected<std::vector<float>> download_rows(vk::Graph& g, vk::TensorId t, uint32_t rows, uint32_t channels, uint64_t first_row) {
  const uint32_t c4 = (channels + 3) / 4;
  std::vector<float> p(size_t(rows) * c4 * 4), out(size_t(rows) * channels);
  EP_RETURN_IF_ERROR(g.download(t, p.data(), p.size() * 4, first_row * c4 * 16));
  for (uint32_t r = 0; r < rows; ++r)
    for (uint32_t c = 0; c < channels; ++c) out[size_t(r) * channels + c] = p[size_t(r) * c4 * 4 + c];
  return out;
}

Status SceneEncoder::write_dump(const std::string& dir) const {
  if (!opt_.dump) return Status(StatusCode::kFailedPrecondition, "created without dumps");
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return Status::error(StatusCode::kIoError, "cannot create '%s'", dir.c_str());
  vk::Graph& g = *graph_;
  const std::span<const uint32_t> cnt = counts_host_;
  const std::string p = dir + "/";
  // Input voxels.
  const uint32_t n0 = cnt[l0_.count_index];
  EP_ASSIGN_OR_RETURN(auto ic, download_coords(g, l0_.coords.tensor, n0));
  EP_RETURN_IF_ERROR(write_i32(p + "input_coords.npy", {n0, 3}, ic));
  EP_ASSIGN_OR_RETURN(auto ifs, download_rows(g, l0_.feats.tensor, n0, 3));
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

Status write_top_down_dump(vk::Graph& g, std::span<const uint32_t> cnt, const nets::TopDown& td, const std::string& name,
                           const std::string& dir) {
  const std::string p = dir + "/" + name + "_level";
  for (int l = 0; l < 4; ++l) {
    const nets::TopDownDump& hd = td.dumps()[l];
    const std::string L = std::to_string(l);
    if (l < 3) {
      const uint32_t nu = cnt[hd.union_count], nup = cnt[hd.up_count];
      EP_ASSIGN_OR_RETURN(auto uc, download_coords(g, hd.up_coords, nup));
      EP_RETURN_IF_ERROR(write_i32(p + L + "_up_coords.npy", {nup, 3}, uc));
      EP_ASSIGN_OR_RETURN(auto uf, download_rows(g, hd.up_feats, nup, hd.up_channels));
      EP_RETURN_IF_ERROR(write_f32(p + L + "_up_feats.npy", {nup, hd.up_channels}, uf));
      EP_ASSIGN_OR_RETURN(auto unc, download_coords(g, hd.union_coords, nu));
      EP_RETURN_IF_ERROR(write_i32(p + L + "_union_coords.npy", {nu, 3}, unc));
      EP_ASSIGN_OR_RETURN(auto unf, download_rows(g, hd.union_feats, nu, hd.union_channels));
      EP_RETURN_IF_ERROR(write_f32(p + L + "_union_feats.npy", {nu, hd.union_channels}, unf));
      std::vector<float> ps(nu);
      EP_RETURN_IF_ERROR(g.download(hd.prune_score, ps.data(), uint64_t(nu) * 4));
      EP_RETURN_IF_ERROR(write_f32(p + L + "_prune_score.npy", {nu}, ps));
      std::vector<uint32_t> keep(nu);
      EP_RETURN_IF_ERROR(g.download(hd.keep, keep.data(), uint64_t(nu) * 4));
      std::vector<uint8_t> k8(keep.begin(), keep.end());
      const uint64_t ks[] = {nu};
      EP_RETURN_IF_ERROR(io::write_npy(p + L + "_keep.npy", io::NpyType::kUint8, ks, k8.data()));
    }
    const uint32_t nr = cnt[hd.rows_count];
    EP_ASSIGN_OR_RETURN(auto hc, download_coords(g, hd.coords, nr));
    EP_RETURN_IF_ERROR(write_i32(p + L + "_coords.npy", {nr, 3}, hc));
    EP_ASSIGN_OR_RETURN(auto of, download_rows(g, hd.out_feats, nr, td.spec().out_channels));
    EP_RETURN_IF_ERROR(write_f32(p + L + "_out_feats.npy", {nr, td.spec().out_channels}, of));
  }
  return Status::ok();
}

}  // namespace ep::perception
