// Detector: the per-frame host work after the scene front end (read-back, decode, NMS).
// Nothing here allocates: every buffer comes from the arena planned at create().
#include <algorithm>
#include <cmath>
#include <cstring>

#include "embodied/core/log.h"
#include "embodied/perception/box_decode.h"
#include "embodied/perception/detector_impl.h"

namespace ep::perception {
namespace {

using Clock = LatencyClock;

float sigmoid(float x) { return 1.f / (1.f + std::exp(-x)); }

}  // namespace

Status Detector::push_frame(const FrameInput& f) {
  Impl& d = *impl_;
  EP_RETURN_IF_ERROR(d.scene.push_frame(f));
  return d.scene.continuous() ? d.post_process() : Status::ok();
}

Status Detector::finish() {
  Impl& d = *impl_;
  EP_RETURN_IF_ERROR(d.scene.finish());
  return d.post_process();
}

Status Detector::set_scene_points(std::span<const float> xyz) { return impl_->scene.set_scene_points(xyz); }

Expected<uint32_t> Detector::copy_voxel_points(std::span<float> out) const {
  const Impl& d = *impl_;
  const uint32_t n = std::min<uint32_t>(d.answer.voxels, static_cast<uint32_t>(out.size() / 3));
  const auto* feats = static_cast<const float*>(d.graph->host_pointer(d.scene.voxel_set().feats.tensor));
  if (!feats) return Status(StatusCode::kUnsupported, "voxel features are not host-visible on this device");
  for (uint32_t i = 0; i < n; ++i) std::memcpy(&out[size_t(i) * 3], feats + size_t(i) * 4, 12);
  return n;
}

Status Detector::Impl::post_process() {
  const auto t0 = Clock::now();
  const std::span<const uint32_t> counts_host = scene.counts_host();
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
  scene.add_latency("host_nms", ms_since(t0));
  scene.add_stage_timings();
  scene.add_latency_total();
  scene.counters().voxel_overflow = scene.overflow() + counts_host[head->overflow_index()];
  answer.frame = scene.answer_frame();
  answer.has_timestamp = scene.answer_has_timestamp();
  answer.timestamp = scene.answer_timestamp();
  answer.boxes = std::span<const DetectionBox>(boxes.data(), sum.boxes);
  answer.dropped_boxes = sum.dropped;
  answer.latency = scene.latency();
  answer.points = scene.points();
  answer.voxels = scene.voxels();
  uint64_t head_rows = 0;
  for (int l = 0; l < 4; ++l) head_rows += answer.head_rows[l] = counts_host[head->outputs()[l].rows_index];
  const uint64_t backbone_rows = scene.backbone_rows();
  answer.rows_total = backbone_rows + head_rows;
  answer.rows_recomputed = (scene.backbone_recomputed() ? backbone_rows : 0) + head_rows;
  return Status::ok();
}

}  // namespace ep::perception
