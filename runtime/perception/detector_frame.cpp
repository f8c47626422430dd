// Detector: the per-frame host work (checks, resize, parameter blocks, read-back, NMS).
// Nothing here allocates: every buffer comes from the arena planned at create().
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>

#include "core/log.h"
#include "ops/image_resize.h"
#include "perception/box_decode.h"
#include "perception/detector_impl.h"
#include "perception/view_geometry.h"

namespace ep::perception {
namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

float sigmoid(float x) { return 1.f / (1.f + std::exp(-x)); }

Status check_frame(const FrameInput& f, const DetectorCapacities& cap, const DetectorOptions& opt) {
  if (!f.bgr || !f.width || !f.height || f.stride < size_t(f.width) * 3) {
    return Status(StatusCode::kInvalidArgument, "frame has no colour image");
  }
  if (f.width > cap.image_width || f.height > cap.image_height) {
    return Status::error(StatusCode::kInvalidArgument, "colour image %ux%u exceeds the planned %ux%u", f.width, f.height,
                         cap.image_width, cap.image_height);
  }
  EP_RETURN_IF_ERROR(check_rigid(f.cam2global, 1e-3, "camera pose"));
  for (double v : f.axis_align) {
    if (!std::isfinite(v)) return Status(StatusCode::kInvalidArgument, "axis-align matrix has a non-finite entry");
  }
  for (double v : f.cam2img) {
    if (!std::isfinite(v)) return Status(StatusCode::kInvalidArgument, "intrinsics have a non-finite entry");
  }
  if (opt.explicit_points) {
    if (f.point_count > cap.points_per_frame) {
      return Status::error(StatusCode::kCapacityExceeded, "%u points exceed the planned %u per frame", f.point_count,
                           cap.points_per_frame);
    }
    if (f.point_count && !f.points) return Status(StatusCode::kInvalidArgument, "frame points missing");
    for (uint32_t i = 0; i < f.point_count * 3; ++i) {
      if (!std::isfinite(f.points[i])) return Status(StatusCode::kInvalidArgument, "a point is not finite");
    }
  } else {
    if (!f.depth || !f.depth_width || !f.depth_height) return Status(StatusCode::kInvalidArgument, "frame has no depth");
    if (f.depth_width > cap.depth_width || f.depth_height > cap.depth_height) {
      return Status::error(StatusCode::kInvalidArgument, "depth image %ux%u exceeds the planned %ux%u", f.depth_width,
                           f.depth_height, cap.depth_width, cap.depth_height);
    }
    if (!(f.depth_shift > 0)) return Status(StatusCode::kInvalidArgument, "depth_shift must be positive");
  }
  return Status::ok();
}

}  // namespace

Status Detector::Impl::prepare_frame(const FrameInput& f, PreparedFrame* p) const {
  EP_RETURN_IF_ERROR(check_frame(f, cap, opt));
  if (f.has_timestamp && have_timestamp && f.timestamp < last_timestamp) {
    return Status::error(StatusCode::kInvalidArgument, "timestamp %.6f goes back (last %.6f)", f.timestamp, last_timestamp);
  }
  if (mode == DetectionMode::kMultiview && views_pushed >= cap.window_views) {
    return Status::error(StatusCode::kCapacityExceeded, "more than %u views for one multi-view answer", cap.window_views);
  }
  // The projection into the original colour image (the resize follows in the view's scale).
  auto proj = projection_matrix(f.cam2img, f.axis_align, f.cam2global);
  if (!proj) return proj.status().with_context("the camera's projection (intrinsics, axis alignment and pose)");
  p->projection = *proj;
  if (!opt.explicit_points) {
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
    df.budget = cap.points_per_frame;
    EP_RETURN_IF_ERROR(ops::encode_depth_frame(depth_cfg, df, &p->depth));
  }
  return Status::ok();
}

Status Detector::Impl::stage_frame(const FrameInput& f, const PreparedFrame& p, uint32_t slot, uint32_t evict) {
  // Colour: the official cv2 INTER_LINEAR resize to 480x480, straight into the staging buffer.
  auto* img = static_cast<uint8_t*>(graph->host_pointer(image_words));
  auto* words = static_cast<uint32_t*>(graph->host_pointer(view_params));
  if (!img || !words) return Status(StatusCode::kInternal, "image or view staging is not host-visible");
  EP_RETURN_IF_ERROR(ops::resize_bgr8({f.bgr, f.width, f.height, f.stride}, {img, kInputSize, kInputSize, kInputSize * 3}));

  // Points: explicit, or the depth image with its parameter block.
  if (opt.explicit_points) {
    auto* pts = static_cast<float*>(graph->host_pointer(points_in));
    for (uint32_t i = 0; i < f.point_count; ++i) {
      pts[i * 4] = f.points[i * 3];
      pts[i * 4 + 1] = f.points[i * 3 + 1];
      pts[i * 4 + 2] = f.points[i * 3 + 2];
      pts[i * 4 + 3] = 0.f;
    }
    const uint32_t counts_words[4] = {f.point_count, 0, 0, 0};
    EP_RETURN_IF_ERROR(graph->write(frame_words, counts_words, sizeof(counts_words)));
  } else {
    EP_RETURN_IF_ERROR(graph->write(depth_params, &p.depth, sizeof(p.depth)));
    EP_RETURN_IF_ERROR(graph->write(depth_words, f.depth, uint64_t(f.depth_width) * f.depth_height * 2));
  }

  // The view in the window. The evicted view's parameters move to the extra entry: its
  // subtraction still needs them.
  const uint32_t N = cap.window_views;
  if (evict != ops::kNoSlot) slot_params[N] = slot_params[evict];
  ops::ViewSlotParams& sp = slot_params[slot];
  sp.active = true;
  sp.projection = p.projection;
  sp.scale_x = float(kInputSize) / float(f.width);
  sp.scale_y = float(kInputSize) / float(f.height);
  slot_frame[slot] = f.index;
  std::span<uint32_t> params(words, ops::view_params_bytes(N) / 4);
  ops::write_view_params_header(params, slot, evict, evict != ops::kNoSlot ? N : ops::kNoSlot);
  for (uint32_t s = 0; s <= N; ++s) ops::write_view_params_slot(params, s, slot_params[s]);
  return Status::ok();
}

Status Detector::push_frame(const FrameInput& f) {
  Impl& d = *impl_;
  const auto t0 = Clock::now();
  // Every check comes before any write: a refused frame leaves the detector exactly as it was.
  PreparedFrame prepared;
  if (Status ok = d.prepare_frame(f, &prepared); !ok.is_ok()) {
    ++d.counters.refused_frames;
    return ok.with_context("frame %lld refused", static_cast<long long>(f.index));
  }
  const uint32_t N = d.cap.window_views;
  const uint32_t slot = d.views_pushed % N;
  const uint32_t evict = (d.mode == DetectionMode::kContinuous && d.views_pushed >= N) ? slot : ops::kNoSlot;
  EP_RETURN_IF_ERROR(d.stage_frame(f, prepared, slot, evict));
  d.latency_count = 0;
  d.latency[d.latency_count++] = {"host_input", ms_since(t0)};
  if (f.has_timestamp) {
    d.have_timestamp = true;
    d.last_timestamp = f.timestamp;
  }
  ++d.views_pushed;
  ++d.counters.frames;
  const auto t1 = Clock::now();
  if (d.mode == DetectionMode::kContinuous) {
    EP_RETURN_IF_ERROR(d.graph->run(d.seg_frame));
    d.latency[d.latency_count++] = {"device", ms_since(t1)};
    return d.post_process(f.index, &f);
  }
  EP_RETURN_IF_ERROR(d.graph->run(d.seg_view));
  d.latency[d.latency_count++] = {"device", ms_since(t1)};
  // Keep this view's points for the scene sample (explicit, or read back from the device).
  const float* src = f.points;
  uint32_t n = f.point_count;
  if (!d.opt.explicit_points) {
    EP_RETURN_IF_ERROR(d.graph->read(d.counts, d.counts_host.data(), kCountWords * 4));
    n = d.counts_host[d.c_points];
    if (!n) ++d.counters.frames_without_depth;
    const auto* dev = static_cast<const float*>(d.graph->host_pointer(d.points_out));
    for (uint32_t i = 0; i < n && d.host_point_count < d.host_points.size() / 3; ++i) {
      float* p = &d.host_points[size_t(d.host_point_count++) * 3];
      p[0] = dev[i * 4];
      p[1] = dev[i * 4 + 1];
      p[2] = dev[i * 4 + 2];
    }
    return Status::ok();
  }
  for (uint32_t i = 0; i < n && d.host_point_count < d.host_points.size() / 3; ++i) {
    std::memcpy(&d.host_points[size_t(d.host_point_count++) * 3], src + size_t(i) * 3, 12);
  }
  return Status::ok();
}

Status Detector::finish() {
  Impl& d = *impl_;
  if (d.mode != DetectionMode::kMultiview) return Status(StatusCode::kFailedPrecondition, "finish() is for multi-view mode");
  if (d.views_pushed == 0) return Status(StatusCode::kFailedPrecondition, "no views pushed");
  const auto t0 = Clock::now();
  // The scene sample: stride_sample(total, scene_points) over the views' points in order.
  const uint32_t n = d.host_point_count, budget = d.cap.scene_points;
  const uint32_t kept = std::min(n, budget);
  auto* pts = static_cast<float*>(d.graph->host_pointer(d.points_in));
  for (uint32_t i = 0; i < kept; ++i) {
    const uint64_t src = n <= budget ? i : (uint64_t(i) * n) / budget;
    pts[i * 4] = d.host_points[src * 3];
    pts[i * 4 + 1] = d.host_points[src * 3 + 1];
    pts[i * 4 + 2] = d.host_points[src * 3 + 2];
    pts[i * 4 + 3] = 0.f;
  }
  const uint32_t words[4] = {kept, 0, 0, 0};
  EP_RETURN_IF_ERROR(d.graph->write(d.frame_words, words, sizeof(words)));
  d.latency_count = 0;
  d.latency[d.latency_count++] = {"host_input", ms_since(t0)};
  const auto t1 = Clock::now();
  EP_RETURN_IF_ERROR(d.graph->run(d.seg_answer));
  d.latency[d.latency_count++] = {"device", ms_since(t1)};
  const int64_t last = d.slot_frame[(d.views_pushed - 1) % d.cap.window_views];
  // The next answer starts from an empty window.
  d.views_pushed = 0;
  d.host_point_count = 0;
  for (auto& s : d.slot_params) s.active = false;
  return d.post_process(last, nullptr);
}

Expected<uint32_t> Detector::copy_voxel_points(std::span<float> out) const {
  const Impl& d = *impl_;
  const uint32_t n = std::min<uint32_t>(d.answer.voxels, static_cast<uint32_t>(out.size() / 3));
  const auto* feats = static_cast<const float*>(d.graph->host_pointer(d.l0.feats.tensor));
  if (!feats) return Status(StatusCode::kUnsupported, "voxel features are not host-visible on this device");
  for (uint32_t i = 0; i < n; ++i) std::memcpy(&out[size_t(i) * 3], feats + size_t(i) * 4, 12);
  return n;
}

Status Detector::Impl::post_process(int64_t frame, const FrameInput* f) {
  const auto t0 = Clock::now();
  EP_RETURN_IF_ERROR(graph->read(counts, counts_host.data(), kCountWords * 4));
  const uint32_t P = nets::pred_row_floats(classes);
  // Candidates: per level the nms_pre rows, best first when the level had more, else in row order.
  candidates = 0;
  for (int l = 0; l < 4; ++l) {
    const nets::HeadLevelOutput& out = head->outputs()[l];
    LevelReadback& rb = readback[l];
    const uint32_t n = std::min(counts_host[out.count_index], nms_pre);
    const uint32_t rows = counts_host[out.rows_index];
    EP_RETURN_IF_ERROR(graph->read(out.coords, rb.coords.data(), uint64_t(n) * 16));
    EP_RETURN_IF_ERROR(graph->read(out.pred, rb.pred.data(), uint64_t(n) * P * 4));
    EP_RETURN_IF_ERROR(graph->read(out.source, rb.source.data(), uint64_t(n) * 4));
    for (uint32_t i = 0; i < n; ++i) {
      const float* row = &rb.pred[size_t(i) * P];
      float m = row[nets::kPredCls];
      for (uint32_t c = 1; c < classes; ++c) m = std::max(m, row[nets::kPredCls + c]);
      rb.key[i] = sigmoid(m) * sigmoid(row[nets::kPredCenter]);
      rb.order[i] = i;
    }
    if (rows > nms_pre) {  // best first, ties to the lower row (std::sort: no scratch buffer)
      std::sort(rb.order.begin(), rb.order.begin() + n, [&](uint32_t a, uint32_t b) {
        return rb.key[a] != rb.key[b] ? rb.key[a] > rb.key[b] : rb.source[a] < rb.source[b];
      });
    }
    for (uint32_t j = 0; j < n; ++j) {
      const uint32_t i = rb.order[j];
      const float* row = &rb.pred[size_t(i) * P];
      const float anchor[3] = {float(rb.coords[i * 4]) * voxel_size, float(rb.coords[i * 4 + 1]) * voxel_size,
                               float(rb.coords[i * 4 + 2]) * voxel_size};
      float bbox_pred[kBboxPredDims];
      for (int k = 0; k < 6; ++k) bbox_pred[k] = face_distance(out.scale, row[nets::kPredReg + k]);
      for (int k = 6; k < 12; ++k) bbox_pred[k] = row[nets::kPredReg + k];
      float* box = &cand_boxes[size_t(candidates) * 9];
      decode_box(std::span<const float, 3>(anchor, 3), std::span<const float, kBboxPredDims>(bbox_pred, kBboxPredDims),
                 std::span<float, kBoxDims>(box, kBoxDims));
      const float centre = sigmoid(row[nets::kPredCenter]);
      float* scores = &cand_scores[size_t(candidates) * classes];
      for (uint32_t c = 0; c < classes; ++c) scores[c] = sigmoid(row[nets::kPredCls + c]) * centre;
      cand_level[candidates] = uint32_t(l);
      cand_row[candidates] = rb.source[i];
      ++candidates;
    }
  }
  NmsOptions no;
  no.score_thr = score_thr;
  no.iou_thr = iou_thr;
  no.max_output_boxes = opt.max_output_boxes;
  no.keep_pitch_roll = opt.keep_pitch_roll;
  const NmsCandidates nc{cand_boxes.subspan(0, size_t(candidates) * 9), cand_scores.subspan(0, size_t(candidates) * classes),
                         classes};
  const NmsOutput nout{out_boxes, out_labels, out_scores, out_candidates};
  EP_ASSIGN_OR_RETURN(NmsSummary sum, rotated_nms(nc, no, NmsWorkspace{nms_capacity, nms_memory}, nout));
  for (uint32_t i = 0; i < sum.boxes; ++i) {
    DetectionBox& b = boxes[i];
    std::memcpy(b.box.data(), &out_boxes[size_t(i) * 9], 36);
    b.label = out_labels[i];
    b.score = out_scores[i];
  }
  latency[latency_count++] = {"host_nms", ms_since(t0)};
  for (const vk::StageTiming& t : graph->timings()) {
    if (latency_count < latency.size() && t.gpu_ms > 0) latency[latency_count++] = {t.name.c_str(), t.gpu_ms};
  }
  counters.voxel_overflow = counts_host[c_overflow] + counts_host[head->overflow_index()];
  answer.frame = frame;
  answer.has_timestamp = f && f->has_timestamp;
  answer.timestamp = f ? f->timestamp : 0;
  answer.boxes = std::span<const DetectionBox>(boxes.data(), sum.boxes);
  answer.dropped_boxes = sum.dropped;
  answer.latency = std::span<const StageTime>(latency.data(), latency_count);
  answer.points = counts_host[c_points];
  answer.voxels = counts_host[l0.count_index];
  for (int l = 0; l < 4; ++l) answer.head_rows[l] = counts_host[head->outputs()[l].rows_index];
  if (f && !opt.explicit_points && counts_host[c_points] == 0) {
    ++counters.frames_without_depth;
    EP_LOG_WARNING("frame %lld has no valid depth: its image is fused, it adds no points", static_cast<long long>(frame));
  }
  return Status::ok();
}

}  // namespace ep::perception
