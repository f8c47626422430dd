// Helpers of the odometry tests: frames from a source URI, and the up direction a source's own
// alignment implies.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Core>

#include <memory>
#include <string>

#include "drivers/drivers_test_support.h"
#include "embodied/drivers/frame.h"
#include "embodied/drivers/source_factory.h"
#include "embodied/odometry/depth_view.h"

namespace ep::odometry::support {

inline DepthView depth_view(const drivers::Frame& f) {
  DepthView d;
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

// The up direction in a frame's camera axes that the frame's own pose and axis alignment
// imply: the aligned world's +z, seen from the camera.
inline Eigen::Vector3d source_up_in_camera(const drivers::Frame& f) {
  const Eigen::Matrix3d a = f.axis_align.topLeftCorner<3, 3>();
  const Eigen::Matrix3d r = f.cam2global.topLeftCorner<3, 3>();
  return (r.transpose() * a.transpose() * Eigen::Vector3d::UnitZ()).normalized();
}

struct OpenedSource {
  std::unique_ptr<drivers::FrameSource> source;
  drivers::Frame frame;
};

inline OpenedSource open_source(const std::string& uri) {
  OpenedSource o;
  auto s = drivers::make_frame_source(uri);
  EXPECT_TRUE(s.has_value()) << s.status().message();
  if (!s) return o;
  o.source = std::move(s).value();
  Status st = o.source->open(drivers::FrameCapacities{1920, 1080, 1920, 1080, 0});
  EXPECT_TRUE(st.is_ok()) << st.message();
  auto f = drivers::Frame::allocate(o.source->info().capacities());
  EXPECT_TRUE(f.has_value());
  if (f) o.frame = std::move(f).value();
  return o;
}

}  // namespace ep::odometry::support
