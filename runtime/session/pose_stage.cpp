#include "embodied/session/pose_stage.h"

#include <Eigen/Dense>

#include <cstdio>

#include "embodied/drivers/align/axis_alignment.h"

namespace ep::session {
namespace {

odometry::DepthView depth_view(const drivers::Frame& f) {
  odometry::DepthView d;
  d.depth = f.depth();
  d.width = f.depth_width;
  d.height = f.depth_height;
  d.depth_shift = f.depth_shift;
  d.fx = f.depth_cam2img(0, 0);
  d.fy = f.depth_cam2img(1, 1);
  d.cx = f.depth_cam2img(0, 2);
  d.cy = f.depth_cam2img(1, 2);
  return d;
}

void refuse(drivers::Frame& f, const Status& why) {
  f.cam2global = Eigen::Matrix4d::Identity();
  f.pose = drivers::PoseState::kRejected;
  f.pose_status = why;
}

}  // namespace

Expected<std::unique_ptr<PoseStage>> PoseStage::create(vk::Context& ctx, vk::KernelCache& kernels,
                                                       const PoseStageOptions& o, const drivers::SourceInfo& info) {
  std::unique_ptr<PoseStage> s(new PoseStage());
  s->options_ = o;
  const uint32_t w = std::max(info.depth_width, 1u), h = std::max(info.depth_height, 1u);
  if (o.odometry) {
    if (!info.depth_width || !info.depth_height)
      return Status::error(StatusCode::kInvalidArgument, "--poses odometry: %s has no depth stream", info.uri.c_str());
    odometry::OdometryConfig c = o.odometry_config;
    c.max_width = w;
    c.max_height = h;
    EP_ASSIGN_OR_RETURN(s->tracker_, odometry::Tracker::create(ctx, kernels, c));
  }
  if (o.up == PoseStageOptions::Up::kAuto) {
    if (!info.depth_width || !info.depth_height)
      return Status::error(StatusCode::kInvalidArgument, "--up auto: %s has no depth stream", info.uri.c_str());
    EP_ASSIGN_OR_RETURN(odometry::UpEstimator e, odometry::UpEstimator::create(w, h, o.up_options));
    s->up_.emplace(std::move(e));
  }
  if (o.up != PoseStageOptions::Up::kSource) s->heights_.reserve(size_t(w) * h);
  if (!o.trajectory_out.empty()) EP_RETURN_IF_ERROR(s->trajectory_.open(o.trajectory_out).with_context("--trajectory-out"));
  return s;
}

uint64_t PoseStage::device_bytes() const { return tracker_ ? tracker_->device_footprint().total() : 0; }

void PoseStage::set_world(uint64_t frame, const Eigen::Matrix4d& first_pose, const Eigen::Matrix4d& a,
                          const odometry::UpEstimate* estimate) {
  WorldFix w;
  if (estimate) w.estimate = *estimate, w.estimated = true;
  w.frame = frame;
  w.axis_align = a;
  // The answers' +z, in the camera's axes: (A T)^-1 rotates it back.
  const Eigen::Matrix3d r = a.topLeftCorner<3, 3>() * first_pose.topLeftCorner<3, 3>();
  w.up_in_first_camera = (r.transpose() * Eigen::Vector3d::UnitZ()).normalized();
  world_ = w;
  const Eigen::Vector3d& u = w.up_in_first_camera;
  const int n = std::snprintf(world_json_buf_, sizeof world_json_buf_, "{\"up_in_first_camera\":[%.6f,%.6f,%.6f]}",
                              u.x(), u.y(), u.z());
  world_json_ = std::string_view(world_json_buf_, n > 0 ? size_t(n) : 0);
  fixed_now_ = fixed_ = true;
}

Status PoseStage::fix_world(drivers::Frame& f) {
  using Up = PoseStageOptions::Up;
  if (options_.up == Up::kSource) {
    // The source's alignment (or --axis-align, applied by the source): reported, not changed.
    if (!options_.odometry) {
      set_world(f.index, f.cam2global, f.axis_align, nullptr);
      return Status::ok();
    }
  }
  Eigen::Vector3d up_world;
  odometry::UpEstimate estimate;
  if (options_.up == Up::kMatrix || (options_.up == Up::kSource && options_.odometry)) {
    // The odometry's world with an explicit matrix (identity without one).
    set_world(f.index, f.cam2global, options_.up == Up::kMatrix ? options_.axis_align : Eigen::Matrix4d::Identity(),
              nullptr);
    return Status::ok();
  }
  if (options_.up == Up::kAuto) {
    if (!f.has_depth()) return Status(StatusCode::kNotFound, "no depth to find the up direction in");
    EP_ASSIGN_OR_RETURN(estimate, up_->estimate(depth_view(f)));
    up_world = f.cam2global.topLeftCorner<3, 3>() * estimate.up;
  } else {  // kVector: in the odometry world (the first camera), or the source's raw world
    up_world = options_.up_vector;
  }
  // drivers/align's rule: R takes up to +z, x and y centred on this camera, the floor at z = 0.
  EP_ASSIGN_OR_RETURN(Eigen::Matrix3d r, drivers::up_rotation(-up_world));
  Eigen::Matrix4d rot4 = Eigen::Matrix4d::Identity();
  rot4.topLeftCorner<3, 3>() = r;
  heights_.clear();
  if (f.has_depth())
    drivers::append_heights(f.depth(), f.depth_width, f.depth_height, f.depth_shift, f.depth_cam2img,
                            drivers::matmul4_ordered(rot4, f.cam2global), &heights_);
  set_world(f.index, f.cam2global, drivers::gravity_alignment(r, f.cam2global, drivers::floor_height(heights_)),
            options_.up == Up::kAuto ? &estimate : nullptr);
  return Status::ok();
}

Status PoseStage::apply(drivers::Frame& f) {
  fixed_now_ = false;
  last_ms_ = 0;
  if (tracker_) {
    if (!f.has_depth()) {
      refuse(f, Status::error(StatusCode::kInvalidArgument, "frame %llu has no depth for the odometry",
                              (unsigned long long)f.index));
      return Status::ok();
    }
    auto r = tracker_->track(depth_view(f));
    if (!r) {
      if (r.status().code() != StatusCode::kInvalidArgument) return r.status();
      refuse(f, r.status().with_context("frame %llu", (unsigned long long)f.index));
      return Status::ok();
    }
    last_track_ = *r;
    last_ms_ = r->total_ms();
    counters_.odometry_lost = tracker_->counters().lost;
    counters_.odometry_resets = tracker_->counters().resets;
    if (r->has_pose()) {
      f.set_pose(r->pose, drivers::PoseState::kEstimated);
    } else {
      refuse(f, r->reason.with_context("frame %llu", (unsigned long long)f.index));
    }
  }
  if (!fixed_) {
    if (!f.has_pose()) return Status::ok();
    if (Status s = fix_world(f); !s.is_ok()) {
      if (s.code() != StatusCode::kNotFound && s.code() != StatusCode::kInvalidArgument) return s;
      ++counters_.waiting_for_up;
      refuse(f, s.with_context("frame %llu: waiting for the up direction (--up auto)", (unsigned long long)f.index));
      return Status::ok();
    }
  }
  if (options_.up != PoseStageOptions::Up::kSource || options_.odometry) f.axis_align = world_->axis_align;
  return Status::ok();
}

Status PoseStage::used(const drivers::Frame& f, bool used, const char* refusal) {
  if (!trajectory_.is_open()) return Status::ok();
  if (used && f.has_pose()) return trajectory_.write_pose(f.timestamp, f.axis_align * f.cam2global);
  const char* why = refusal ? refusal : f.pose_status.is_ok() ? "no pose" : f.pose_status.message();
  return trajectory_.write_missing(f.index, f.timestamp, why);
}

}  // namespace ep::session
