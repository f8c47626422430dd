// OccupancyPredictor: the per-frame host work (checks, resize, parameter blocks, the range
// filter and its fallback, read-back). Nothing here allocates: every buffer comes from the arena
// planned at create().
#include <algorithm>
#include <cmath>
#include <cstring>

#include "embodied/core/log.h"
#include "embodied/perception/occupancy_impl.h"

namespace ep::perception {
namespace {

using Clock = LatencyClock;

// Strictly inside the point-cloud range, in float32 comparisons (the official in_range_3d).
bool in_range(const std::array<float, 6>& r, const float* p) {
  return p[0] > r[0] && p[1] > r[1] && p[2] > r[2] && p[0] < r[3] && p[1] < r[4] && p[2] < r[5];
}

}  // namespace

Status OccupancyPredictor::Impl::prepare_frame(const FrameInput& f, PreparedFrame* p) const {
  EP_RETURN_IF_ERROR(gate.check(f));
  if (mode == OccupancyMode::kMultiview) EP_RETURN_IF_ERROR(window.check_room());
  // The projection into the original colour image (the resize follows in the view's scale).
  EP_ASSIGN_OR_RETURN(p->projection, projection_matrix(f.cam2img, f.axis_align, f.cam2global));
  if (!opt.explicit_points) EP_RETURN_IF_ERROR(depth.encode(f, &p->depth));
  return Status::ok();
}

Status OccupancyPredictor::Impl::stage_frame(const FrameInput& f, const PreparedFrame& p, ViewWindow::Step step) {
  auto* words = static_cast<uint32_t*>(graph->host_pointer(view_params));
  if (!words) return Status(StatusCode::kInternal, "view parameters are not host-visible");
  EP_RETURN_IF_ERROR(image.write(*graph, f));
  if (!opt.explicit_points) EP_RETURN_IF_ERROR(depth.write(*graph, f, p.depth));
  window.stage(std::span<uint32_t>(words, ops::view_params_bytes(cap.window_views) / 4), step, p.projection,
               image.scale_x(f), image.scale_y(f), f.index);
  return Status::ok();
}

uint32_t OccupancyPredictor::Impl::stage_points(const float* xyz, uint32_t n, bool vec4, bool in_range_only, uint32_t at) {
  auto* dst = static_cast<float*>(graph->host_pointer(points_in));
  const uint32_t capacity = static_cast<uint32_t>(graph->tensor_bytes(points_in) / 16);
  const uint32_t step = vec4 ? 4 : 3;
  uint32_t w = at;
  for (uint32_t i = 0; i < n; ++i) {
    const float* p = xyz + size_t(i) * step;
    if (in_range_only && !in_range(rules.range, p)) continue;
    if (w >= capacity) {
      ++counters.dropped_points;
      continue;
    }
    dst[size_t(w) * 4] = p[0];
    dst[size_t(w) * 4 + 1] = p[1];
    dst[size_t(w) * 4 + 2] = p[2];
    dst[size_t(w) * 4 + 3] = 0.f;
    ++w;
  }
  return w - at;
}

Status OccupancyPredictor::Impl::run_answer(int64_t frame, const FrameInput* f, uint32_t points, bool reset, bool fallback) {
  const uint32_t words[4] = {points, 0, 0, 0};
  EP_RETURN_IF_ERROR(graph->write(frame_words, words, sizeof(words)));
  const auto t0 = Clock::now();
  if (reset) EP_RETURN_IF_ERROR(graph->run(seg_reset));
  EP_RETURN_IF_ERROR(graph->run(seg_answer));
  latency.add("device_answer", ms_since(t0));
  const auto t1 = Clock::now();
  EP_RETURN_IF_ERROR(graph->read(counts, counts_host.data(), kOccCountWords * 4));
  EP_RETURN_IF_ERROR(graph->read(labels_out, labels_u32.data(), labels_u32.size() * 4));
  uint32_t occupied = 0;
  for (size_t i = 0; i < labels.size(); ++i) {
    labels[i] = static_cast<uint8_t>(labels_u32[i]);
    occupied += labels[i] != 0;
  }
  latency.add("host_output", ms_since(t1));
  latency.add_all_stage_timings(*graph);
  latency.add_total();
  counters.voxel_overflow = counts_host[voxels.counters().overflow];
  answer.frame = frame;
  answer.has_timestamp = f && f->has_timestamp;
  answer.timestamp = f ? f->timestamp : 0;
  answer.labels = labels;
  answer.occupied = occupied;
  answer.latency = latency.entries();
  answer.points = points;
  answer.voxels = counts_host[voxels.rows().count_index];
  answer.range_fallback = fallback;
  return Status::ok();
}

Status OccupancyPredictor::push_frame(const FrameInput& f) {
  Impl& d = *impl_;
  const auto t0 = Clock::now();
  // Every check comes before any write: a refused frame leaves the predictor exactly as it was.
  Impl::PreparedFrame prepared;
  if (Status ok = d.prepare_frame(f, &prepared); !ok.is_ok()) {
    ++d.counters.refused_frames;
    return ok.with_context("frame %lld refused", static_cast<long long>(f.index));
  }
  const bool evicting = d.mode == OccupancyMode::kContinuous && !d.opt.recompute_image_volume;
  EP_RETURN_IF_ERROR(d.stage_frame(f, prepared, d.window.next(evicting)));
  d.latency.clear();
  d.latency.add("host_input", ms_since(t0));
  d.gate.accept(f);
  d.window.advance();
  ++d.counters.frames;
  const auto t1 = Clock::now();
  EP_RETURN_IF_ERROR(d.graph->run(d.seg_view));
  d.latency.add("device_view", ms_since(t1));

  // This view's points: explicit, or read back from the device.
  const auto t2 = Clock::now();
  const float* pts = f.points;
  uint32_t n = f.point_count;
  bool vec4 = false;
  if (!d.opt.explicit_points) {
    EP_RETURN_IF_ERROR(d.graph->read(d.counts, d.counts_host.data(), kOccCountWords * 4));
    n = std::min(d.counts_host[d.voxels.points_index()], d.cap.points_per_frame);
    pts = static_cast<const float*>(d.graph->host_pointer(d.depth.points_read_back()));
    vec4 = true;
    if (!n) {
      ++d.counters.frames_without_depth;
      EP_LOG_WARNING("frame %lld has no valid depth: its image is fused, it adds no points", static_cast<long long>(f.index));
    }
  }
  const uint32_t step = vec4 ? 4 : 3;
  if (d.mode == OccupancyMode::kMultiview) {
    for (uint32_t i = 0; i < n && !d.scene_points_given; ++i) {  // the scene's given points replace the views'
      if (d.host_point_count >= d.host_points.size() / 3) {
        d.counters.dropped_points += n - i;
        break;
      }
      std::memcpy(&d.host_points[size_t(d.host_point_count++) * 3], pts + size_t(i) * step, 12);
    }
    d.latency.add("host_points", ms_since(t2));
    return Status::ok();
  }
  // Continuous: the points of frames 0..k, range-filtered as a whole (NOTES.md 9.4). While
  // fewer than min_points of them are in range, the set holds every point (clamped) and the
  // in-range ones wait in `pending`; the frame that reaches min_points rebuilds the set from
  // the in-range points alone, which the later frames extend.
  uint32_t n_in = 0;
  for (uint32_t i = 0; i < n; ++i) n_in += in_range(d.rules.range, pts + size_t(i) * step);
  d.in_range_total += n_in;
  uint32_t staged = 0;
  bool reset = false, fallback = false;
  if (d.in_range_total < d.rules.min_points) {
    fallback = true;
    staged = d.stage_points(pts, n, vec4, false, 0);
    for (uint32_t i = 0; i < n; ++i) {
      const float* p = pts + size_t(i) * step;
      if (in_range(d.rules.range, p) && d.pending_count < d.pending.size() / 3) {
        std::memcpy(&d.pending[size_t(d.pending_count++) * 3], p, 12);
      }
    }
    d.set_has_fallback_points = true;
  } else if (d.set_has_fallback_points) {
    reset = true;
    staged = d.stage_points(d.pending.data(), d.pending_count, false, false, 0);
    staged += d.stage_points(pts, n, vec4, true, staged);
    d.pending_count = 0;
    d.set_has_fallback_points = false;
  } else {
    staged = d.stage_points(pts, n, vec4, true, 0);
  }
  d.latency.add("host_points", ms_since(t2));
  return d.run_answer(f.index, &f, staged, reset, fallback);
}

Status OccupancyPredictor::finish() {
  Impl& d = *impl_;
  if (d.mode != OccupancyMode::kMultiview) return Status(StatusCode::kFailedPrecondition, "finish() is for multi-view mode");
  if (d.window.views_pushed() == 0) return Status(StatusCode::kFailedPrecondition, "no views pushed");
  const auto t0 = Clock::now();
  // Range filter over all the views' points (all of them when fewer than min_points are in
  // range), then the deterministic sample stride_sample(n, scene_points) (NOTES.md 9.3).
  uint32_t m = 0;
  for (uint32_t i = 0; i < d.host_point_count; ++i) m += in_range(d.rules.range, &d.host_points[size_t(i) * 3]);
  const bool fallback = m < d.rules.min_points;
  if (!fallback) {  // compact the in-range points in place, in order
    uint32_t w = 0;
    for (uint32_t i = 0; i < d.host_point_count; ++i) {
      const float* p = &d.host_points[size_t(i) * 3];
      if (in_range(d.rules.range, p)) std::memmove(&d.host_points[size_t(w++) * 3], p, 12);
    }
  } else {
    m = d.host_point_count;
  }
  const uint32_t budget = d.rules.scene_points, kept = std::min(m, budget);
  auto* dst = static_cast<float*>(d.graph->host_pointer(d.points_in));
  for (uint32_t i = 0; i < kept; ++i) {
    const uint64_t src = m <= budget ? i : (uint64_t(i) * m) / budget;
    std::memcpy(dst + size_t(i) * 4, &d.host_points[src * 3], 12);
    dst[size_t(i) * 4 + 3] = 0.f;
  }
  d.latency.clear();
  d.latency.add("host_input", ms_since(t0));
  Status s = d.run_answer(d.window.last_frame(), nullptr, kept, true, fallback);
  // The next answer starts from an empty window and the views' own points.
  d.window.reset();
  d.host_point_count = 0;
  d.scene_points_given = false;
  return s;
}

Status OccupancyPredictor::set_scene_points(std::span<const float> xyz) {
  Impl& d = *impl_;
  if (d.mode != OccupancyMode::kMultiview) {
    return Status(StatusCode::kFailedPrecondition, "scene points are for multi-view mode (continuous takes each view's)");
  }
  if (xyz.size() % 3) return Status(StatusCode::kInvalidArgument, "scene points must be xyz rows");
  const size_t rows = xyz.size() / 3, capacity = d.host_points.size() / 3;
  if (rows > capacity) {
    return Status::error(StatusCode::kCapacityExceeded,
                         "%zu given scene points exceed the multi-view capacity of %zu points (%u views x %u points)",
                         rows, capacity, d.cap.window_views, d.cap.points_per_frame);
  }
  for (float v : xyz) {
    if (!std::isfinite(v)) return Status(StatusCode::kInvalidArgument, "a given scene point is not finite");
  }
  if (rows) std::memcpy(d.host_points.data(), xyz.data(), rows * 12);
  d.host_point_count = uint32_t(rows);
  d.scene_points_given = rows > 0;
  return Status::ok();
}

}  // namespace ep::perception
