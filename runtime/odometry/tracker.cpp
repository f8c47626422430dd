#include "embodied/odometry/tracker.h"

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>

#include "embodied/odometry/icp_solver.h"
#include "embodied/odometry/tracking_checks.h"
#include "embodied/ops/depth_pyramid.h"
#include "embodied/ops/icp_reduce.h"
#include "embodied/ops/tsdf_volume.h"

namespace ep::odometry {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

std::array<double, 12> rows_of(const Eigen::Matrix4d& m) {
  std::array<double, 12> a{};
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 4; ++k) a[r * 4 + k] = m(r, k);
  return a;
}

}  // namespace

const char* track_state_name(TrackState s) {
  switch (s) {
    case TrackState::kStarted: return "started";
    case TrackState::kTracked: return "tracked";
    case TrackState::kLost: return "lost";
    case TrackState::kReset: return "reset";
  }
  return "?";
}

Status check_odometry_config(const OdometryConfig& c) {
  EP_RETURN_IF_ERROR(ops::check_depth_pyramid_config(c.pyramid()).with_context("odometry"));
  EP_RETURN_IF_ERROR(ops::check_tsdf_config(c.tsdf()).with_context("odometry"));
  for (uint32_t l = 0; l < c.levels; ++l)
    if (c.iterations[l] > 100) return Status::error(StatusCode::kInvalidArgument, "odometry: level %u: over 100 iterations", l);
  if (c.iterations[c.levels - 1] == 0)
    return Status(StatusCode::kInvalidArgument, "odometry: the coarsest level needs an iteration");
  if (c.model_level >= c.levels) return Status(StatusCode::kInvalidArgument, "odometry: the model level is not a level");
  if (!(c.min_depth_m >= 0) || !(c.max_depth_m > c.min_depth_m) || !(c.integrate_max_depth_m > 0))
    return Status(StatusCode::kInvalidArgument, "odometry: the depth range needs 0 <= min < max");
  const double span = double(c.blocks_per_axis) * ops::kTsdfBlockSide * c.voxel_m;
  if (!(c.integrate_max_depth_m * 1.2 < span))
    return Status::error(StatusCode::kInvalidArgument,
                         "odometry: the volume spans %.2f m, too little for fusing depth up to %.2f m", span,
                         c.integrate_max_depth_m);
  if (!(c.trunc_m >= c.voxel_m) || c.max_weight == 0 || c.max_weight > ops::kTsdfMaxWeight)
    return Status(StatusCode::kInvalidArgument, "odometry: truncation under a voxel, or a bad weight cap");
  const TrackingBounds& b = c.bounds;
  if (!(b.min_inlier_fraction >= 0 && b.min_inlier_fraction <= 1) || !(b.max_rms_m > 0) || !(b.max_step_m > 0) ||
      !(b.max_step_deg > 0) || b.reset_after == 0)
    return Status(StatusCode::kInvalidArgument, "odometry: bad tracking bounds");
  return Status::ok();
}

struct Tracker::Impl {
  std::unique_ptr<vk::Graph> graph;
  vk::TensorId raw, camera, step, tsdf_frame;
  vk::TensorId metres, source[ops::kMaxDepthLevels], source_normals[ops::kMaxDepthLevels];
  vk::TensorId model[ops::kMaxDepthLevels], model_normals[ops::kMaxDepthLevels];
  vk::TensorId partials[ops::kMaxDepthLevels];
  vk::TensorId voxels, tags, list, counts;
  uint32_t seg_prepare = 0, seg_icp[ops::kMaxDepthLevels] = {}, seg_fuse = 0, seg_reset = 0;
  uint64_t partial_floats[ops::kMaxDepthLevels] = {};
  ops::DepthCameraBlock camera_block{};
  ops::IcpStepBlock step_block{};
  ops::TsdfFrameBlock frame_block{};
};

Tracker::Tracker(const OdometryConfig& c) : config_(c), impl_(std::make_unique<Impl>()) {}
Tracker::~Tracker() = default;

const vk::Footprint& Tracker::device_footprint() const { return impl_->graph->footprint(); }

Expected<std::unique_ptr<Tracker>> Tracker::create(vk::Context& ctx, vk::KernelCache& kernels, const OdometryConfig& c) {
  EP_RETURN_IF_ERROR(check_odometry_config(c));
  std::unique_ptr<Tracker> t(new Tracker(c));
  Impl& m = *t->impl_;
  const ops::DepthPyramidConfig pc = c.pyramid();
  const ops::TsdfConfig tc = c.tsdf();
  using vk::MemoryCategory;
  vk::GraphBuilder g(ctx, kernels);
  m.raw = g.tensor("odometry.raw_depth", ops::depth_raw_bytes(pc), MemoryCategory::kStaging);
  m.camera = g.tensor("odometry.camera", ops::depth_camera_bytes(), MemoryCategory::kStaging);
  m.step = g.tensor("odometry.icp_step", ops::icp_step_bytes(), MemoryCategory::kStaging);
  m.tsdf_frame = g.tensor("odometry.tsdf_frame", ops::tsdf_frame_bytes(), MemoryCategory::kStaging);
  m.metres = g.tensor("odometry.metres", ops::depth_level_bytes(pc, 0), MemoryCategory::kState);
  for (uint32_t l = 0; l < c.levels; ++l) {
    m.source[l] = g.tensor("odometry.source_depth", ops::depth_level_bytes(pc, l), MemoryCategory::kState);
    m.source_normals[l] = g.tensor("odometry.source_normals", ops::depth_normal_bytes(pc, l), MemoryCategory::kState);
    m.model[l] = g.tensor("odometry.model_depth", ops::depth_level_bytes(pc, l), MemoryCategory::kState);
    m.model_normals[l] = g.tensor("odometry.model_normals", ops::depth_normal_bytes(pc, l), MemoryCategory::kState);
    const uint32_t rows = c.max_height >> l;
    m.partials[l] = g.tensor("odometry.icp_partials", ops::icp_partial_bytes(rows), MemoryCategory::kStaging);
    m.partial_floats[l] = ops::icp_partial_bytes(rows) / 4;
  }
  m.voxels = g.tensor("odometry.tsdf_voxels", ops::tsdf_voxel_bytes(tc), MemoryCategory::kState);
  m.tags = g.tensor("odometry.tsdf_tags", ops::tsdf_tag_bytes(tc), MemoryCategory::kState);
  m.list = g.tensor("odometry.tsdf_list", ops::tsdf_list_bytes(tc), MemoryCategory::kState);
  m.counts = g.tensor("odometry.tsdf_counts", ops::kTsdfCountsBytes, MemoryCategory::kStaging);

  // The frame's pyramid.
  g.begin_stage("odometry_prepare");
  m.seg_prepare = 0;
  EP_RETURN_IF_ERROR(ops::record_depth_convert(g, pc, m.raw, m.camera, m.metres, m.source[0]));
  for (uint32_t l = 0; l + 1 < c.levels; ++l)
    EP_RETURN_IF_ERROR(ops::record_depth_downsample(g, pc, l, m.camera, m.source[l], m.source[l + 1]));
  for (uint32_t l = 0; l < c.levels; ++l)
    EP_RETURN_IF_ERROR(ops::record_depth_normals(g, pc, l, m.camera, m.source[l], m.source_normals[l]));
  // One ICP step per level.
  for (uint32_t l = 0; l < c.levels; ++l) {
    m.seg_icp[l] = g.begin_segment("odometry_icp");
    g.begin_stage("odometry_icp");
    const uint32_t ml = std::max(l, c.model_level);
    EP_RETURN_IF_ERROR(ops::record_icp_reduce(g, pc, l, ml, m.camera, m.step, m.source[l], m.source_normals[l],
                                              m.model[ml], m.model_normals[ml], m.partials[l]));
  }
  // Fusion, and the model for the next frame.
  m.seg_fuse = g.begin_segment("odometry_fuse");
  g.begin_stage("odometry_fuse");
  g.fill(m.counts, 0, ops::kTsdfCountsBytes, 0);
  EP_RETURN_IF_ERROR(ops::record_tsdf_integrate(g, tc, pc, m.camera, m.tsdf_frame, m.metres, m.voxels, m.tags, m.list,
                                                m.counts));
  const uint32_t ml = c.model_level;
  EP_RETURN_IF_ERROR(ops::record_tsdf_raycast(g, tc, pc, ml, m.camera, m.tsdf_frame, ml ? m.source[ml] : m.metres,
                                              m.voxels, m.tags, m.model[ml]));
  for (uint32_t l = ml; l + 1 < c.levels; ++l)
    EP_RETURN_IF_ERROR(ops::record_depth_downsample(g, pc, l, m.camera, m.model[l], m.model[l + 1]));
  for (uint32_t l = ml; l < c.levels; ++l)
    EP_RETURN_IF_ERROR(ops::record_depth_normals(g, pc, l, m.camera, m.model[l], m.model_normals[l]));
  // A model restart empties every slot.
  m.seg_reset = g.begin_segment("odometry_reset");
  g.fill(m.tags, 0, ops::tsdf_tag_bytes(tc), 0);
  EP_RETURN_IF_ERROR(g.status());
  EP_ASSIGN_OR_RETURN(m.graph, g.build());
  return t;
}

Status Tracker::upload(const DepthView& d) {
  // Everything checked before anything is written: a bad frame changes nothing.
  EP_RETURN_IF_ERROR(check_depth_view(d, config_.max_width, config_.max_height).with_context("odometry"));
  ops::DepthCamera cam;
  cam.width = d.width;
  cam.height = d.height;
  cam.depth_shift = d.depth_shift;
  cam.min_depth_m = config_.min_depth_m;
  cam.max_depth_m = config_.max_depth_m;
  cam.sigma_space_px = config_.sigma_space_px;
  cam.sigma_depth_m = config_.sigma_depth_m;
  cam.fx = d.fx;
  cam.fy = d.fy;
  cam.cx = d.cx;
  cam.cy = d.cy;
  ops::DepthCameraBlock block;
  EP_RETURN_IF_ERROR(ops::encode_depth_camera(config_.pyramid(), cam, &block).with_context("odometry"));
  Impl& m = *impl_;
  m.camera_block = block;
  width_ = d.width;
  height_ = d.height;
  EP_RETURN_IF_ERROR(m.graph->write(m.camera, &block, sizeof(block)));
  return m.graph->write(m.raw, d.depth, uint64_t(d.width) * d.height * 2);
}

Status Tracker::fuse(const Eigen::Matrix4d& pose) {
  Impl& m = *impl_;
  ops::TsdfFrame f;
  f.camera_to_world = rows_of(pose);
  f.trunc_m = config_.trunc_m;
  f.max_depth_m = config_.integrate_max_depth_m;
  f.max_weight = config_.max_weight;
  f.frame = ++frame_id_;
  EP_RETURN_IF_ERROR(ops::encode_tsdf_frame(config_.tsdf(), m.camera_block, f, &m.frame_block));
  EP_RETURN_IF_ERROR(m.graph->write(m.tsdf_frame, &m.frame_block, sizeof(m.frame_block)));
  EP_RETURN_IF_ERROR(m.graph->run(m.seg_fuse));
  const auto* counts = static_cast<const uint32_t*>(m.graph->host_pointer(m.counts));
  counters_.lost_claims += counts[1];
  model_pose_ = pose;
  has_model_ = true;
  return Status::ok();
}

Status Tracker::restart_model(const Eigen::Matrix4d& pose) {
  EP_RETURN_IF_ERROR(impl_->graph->run(impl_->seg_reset));
  velocity_ = Eigen::Matrix4d::Identity();
  return fuse(pose);
}

Status Tracker::read_model_depth(float* out, uint64_t floats) const {
  if (floats < uint64_t(width_) * height_) return Status(StatusCode::kInvalidArgument, "model depth: buffer too small");
  return impl_->graph->download(impl_->model[0], out, uint64_t(width_) * height_ * 4);
}

Expected<TrackResult> Tracker::track(const DepthView& depth) {
  Impl& m = *impl_;
  TrackResult r;
  auto t0 = Clock::now();
  EP_RETURN_IF_ERROR(upload(depth));
  EP_RETURN_IF_ERROR(m.graph->run(m.seg_prepare));
  r.prepare_ms = ms_since(t0);
  ++counters_.frames;

  if (!has_model_) {  // the first frame: the world's origin
    t0 = Clock::now();
    EP_RETURN_IF_ERROR(fuse(model_pose_));
    r.fuse_ms = ms_since(t0);
    r.state = TrackState::kStarted;
    r.pose = model_pose_;
    ++counters_.tracked;
    return r;
  }

  // ICP of this frame against the model seen from model_pose_, coarse to fine.
  t0 = Clock::now();
  Eigen::Matrix4d step = velocity_;  // source camera -> model camera
  IcpSystem last;
  Status failure;
  for (int l = int(config_.levels) - 1; l >= 0 && failure.is_ok(); --l) {
    for (uint32_t it = 0; it < config_.iterations[l]; ++it) {
      ops::IcpStep s;
      s.source_to_model = rows_of(step);
      s.max_distance_m = config_.max_distance_m;
      s.min_normal_cos = config_.min_normal_cos;
      s.huber_m = config_.huber_m;
      EP_RETURN_IF_ERROR(ops::encode_icp_step(m.camera_block, s, &m.step_block));
      EP_RETURN_IF_ERROR(m.graph->write(m.step, &m.step_block, sizeof(m.step_block)));
      EP_RETURN_IF_ERROR(m.graph->run(m.seg_icp[l]));
      const auto* rows = static_cast<const float*>(m.graph->host_pointer(m.partials[l]));
      last = sum_partials({rows, m.partial_floats[l]});
      ++r.iterations;
      auto xi = solve_increment(last);
      if (!xi) {
        failure = Status::error(StatusCode::kOutOfRange, "tracking lost at level %d: %s", l, xi.status().message());
        break;
      }
      step = se3_exp(*xi) * step;
      reorthonormalise(&step);
      if (xi->head<3>().norm() < config_.converged_rad && xi->tail<3>().norm() < config_.converged_m) break;
    }
  }
  r.icp_ms = ms_since(t0);
  // The sums of the last step describe the pose before its increment; at convergence the
  // difference is below the increment bound.
  r.inliers = last.inliers;
  r.valid_pixels = last.valid_source;
  r.rms_m = last.rms_m();
  if (failure.is_ok()) {
    IcpOutcome o;
    o.inliers = last.inliers;
    o.valid_source = last.valid_source;
    o.rms_m = r.rms_m;
    o.step = step;
    o.frames_since_tracked = lost_streak_ + 1;
    failure = check_tracking(config_.bounds, o);
  }
  t0 = Clock::now();
  if (!failure.is_ok()) {
    ++counters_.lost;
    r.reason = failure;
    r.state = TrackState::kLost;
    velocity_ = Eigen::Matrix4d::Identity();
    if (++lost_streak_ >= config_.bounds.reset_after) {
      // The model is out of reach: start again from this frame at the last tracked pose.
      EP_RETURN_IF_ERROR(restart_model(model_pose_));
      ++counters_.resets;
      lost_streak_ = 0;
      r.state = TrackState::kReset;
      r.reason = failure.with_context("model restarted after %u lost frames", config_.bounds.reset_after);
    }
    r.fuse_ms = ms_since(t0);
    return r;
  }
  const Eigen::Matrix4d pose = model_pose_ * step;
  velocity_ = lost_streak_ == 0 ? step : Eigen::Matrix4d(Eigen::Matrix4d::Identity());
  lost_streak_ = 0;
  EP_RETURN_IF_ERROR(fuse(pose));
  r.fuse_ms = ms_since(t0);
  r.state = TrackState::kTracked;
  r.pose = pose;
  ++counters_.tracked;
  return r;
}

}  // namespace ep::odometry
