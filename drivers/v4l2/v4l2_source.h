// v4l2:/dev/videoN[?depth=/dev/videoM&width=&height=&format=&depth_format=&fps=&buffers=
//                  &depth_shift=&max_skew_ms=&intrinsics=FILE&depth_intrinsics=FILE]
//
// A colour node (YUYV, UYVY, RGB24, BGR24 or MJPEG, converted to BGR by libv4lconvert) and
// optionally a depth node (Z16 or Y16, passed through), paired by buffer timestamp: the
// newest colour and depth buffers within max_skew_ms of each other make one frame; the older
// of an unmatched pair is given back to the device. A node given alone that only offers depth
// formats makes a depth-only source. Unplug (ENODEV, POLLERR/POLLHUP) gives kUnavailable and
// later calls reconnect with back-off. V4L2 does not report intrinsics: they come from the
// intrinsics files, else a 60-degree horizontal field of view is assumed (and logged).
#pragma once

#include <memory>
#include <optional>

#include "embodied/drivers/frame_source.h"
#include "embodied/drivers/source_factory.h"
#include "embodied/drivers/source_uri.h"
#include "embodied/drivers/v4l2/v4l2_formats.h"
#include "embodied/drivers/v4l2/v4l2_node.h"

namespace ep::drivers::v4l2 {

struct V4l2SourceOptions {
  NodeConfig colour;               // the URI's path
  std::optional<NodeConfig> depth; // ?depth=
  float depth_shift = 1000.f;      // depth units per metre (RealSense D4xx default: 1 mm)
  double max_skew_s = 0.020;
  std::optional<Eigen::Matrix4d> intrinsics, depth_intrinsics;
};

class V4l2Source final : public FrameSource {
 public:
  V4l2Source(std::string uri, V4l2SourceOptions options, V4l2Io& io = system_io());
  Status open(const FrameCapacities& limits) override;
  Status next(Frame& frame, std::chrono::milliseconds timeout) override;
  const SourceInfo& info() const override { return info_; }
  void close() override;

  uint64_t unmatched_dropped() const { return unmatched_; }
  const Node& colour_node() const { return *colour_; }
  const Node* depth_node() const { return depth_.get(); }

 private:
  struct Held {
    bool valid = false;
    DequeuedBuffer buffer;
  };
  Status deliver(Frame& frame);
  void release(Node& node, Held& held);
  Status on_reconnect(Node& node);

  std::string uri_;
  V4l2SourceOptions options_;
  V4l2Io& io_;
  SourceInfo info_;
  std::unique_ptr<Node> colour_, depth_;
  Node* depth_only_ = nullptr;  // the URI's node when it carries depth
  ColourConverter converter_;
  Held held_colour_, held_depth_;
  Eigen::Matrix4d k_colour_ = Eigen::Matrix4d::Identity(), k_depth_ = Eigen::Matrix4d::Identity();
  uint64_t frames_ = 0;
  uint64_t unmatched_ = 0;
  uint64_t colour_unplugs_seen_ = 0;
  bool opened_ = false;
};

Expected<std::unique_ptr<FrameSource>> make_v4l2_source(const SourceUri& uri, const SourceOptions& options);

// /dev/video* nodes that answer VIDIOC_QUERYCAP as capture devices (for `embodied devices`).
struct V4l2NodeDescription {
  std::string path, card, driver, formats;
};
std::vector<V4l2NodeDescription> list_v4l2_nodes(V4l2Io& io = system_io());

}  // namespace ep::drivers::v4l2
