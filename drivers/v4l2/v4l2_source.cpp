#include "embodied/drivers/v4l2/v4l2_source.h"

#include <fcntl.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>

#include "embodied/core/log.h"
#include "embodied/drivers/recorded/matrix_text.h"

namespace ep::drivers::v4l2 {

V4l2Source::V4l2Source(std::string uri, V4l2SourceOptions options, V4l2Io& io)
    : uri_(std::move(uri)), options_(std::move(options)), io_(io) {
  info_.uri = uri_;
  info_.kind = "v4l2";
  info_.live = true;
}

static Eigen::Matrix4d default_intrinsics(uint32_t w, uint32_t h) {
  const double f = (w / 2.0) / std::tan(30.0 * M_PI / 180.0);  // 60 degrees horizontal
  return pinhole(f, f, (w - 1) / 2.0, (h - 1) / 2.0);
}

Status V4l2Source::open(const FrameCapacities& limits) {
  colour_ = std::make_unique<Node>(io_, options_.colour);
  EP_RETURN_IF_ERROR(colour_->open());
  const bool main_is_depth = is_depth_format(colour_->format().pixelformat);
  if (main_is_depth && options_.depth)
    return Status::error(StatusCode::kInvalidArgument, "%s: %s streams depth, but a separate depth node was given",
                         uri_.c_str(), options_.colour.path.c_str());
  if (options_.depth) {
    depth_ = std::make_unique<Node>(io_, *options_.depth);
    EP_RETURN_IF_ERROR(depth_->open());
  }
  depth_only_ = main_is_depth ? colour_.get() : depth_.get();
  if (!main_is_depth) {
    info_.colour_width = colour_->format().width;
    info_.colour_height = colour_->format().height;
    EP_RETURN_IF_ERROR(converter_.create(io_, colour_->fd()));
  }
  if (depth_only_) {
    info_.depth_width = depth_only_->format().width;
    info_.depth_height = depth_only_->format().height;
  }
  if (info_.colour_width > limits.colour_width || info_.colour_height > limits.colour_height ||
      info_.depth_width > limits.depth_width || info_.depth_height > limits.depth_height)
    return Status::error(StatusCode::kCapacityExceeded,
                         "%s: the device gives colour %ux%u and depth %ux%u; the capacities are %ux%u and %ux%u",
                         uri_.c_str(), info_.colour_width, info_.colour_height, info_.depth_width, info_.depth_height,
                         limits.colour_width, limits.colour_height, limits.depth_width, limits.depth_height);
  info_.depth_shift = options_.depth_shift;
  info_.scene_name = colour_->card();
  if (options_.intrinsics) {
    k_colour_ = *options_.intrinsics;
  } else if (info_.colour_width) {
    k_colour_ = default_intrinsics(info_.colour_width, info_.colour_height);
    EP_LOG_WARNING("%s: no intrinsics given; assuming a 60-degree horizontal field of view", uri_.c_str());
  }
  if (options_.depth_intrinsics) k_depth_ = *options_.depth_intrinsics;
  else if (info_.depth_width)
    k_depth_ = options_.intrinsics && !main_is_depth ? k_colour_ : default_intrinsics(info_.depth_width, info_.depth_height);
  if (main_is_depth && options_.intrinsics) k_depth_ = *options_.intrinsics;
  opened_ = true;
  return Status::ok();
}

void V4l2Source::close() {
  converter_.destroy();
  if (colour_) colour_->close();
  if (depth_) depth_->close();
  held_colour_ = {};
  held_depth_ = {};
  opened_ = false;
}

void V4l2Source::release(Node& node, Held& held) {
  if (held.valid) (void)node.requeue(held.buffer.index);
  held.valid = false;
}

Status V4l2Source::on_reconnect(Node& node) {
  // The node's fd changed: bind the converter to the new one (driver scope; rare).
  if (&node == colour_.get() && depth_only_ != colour_.get()) return converter_.create(io_, colour_->fd());
  return Status::ok();
}

Status V4l2Source::deliver(Frame& frame) {
  Status s;
  frame.colour_width = frame.colour_height = frame.depth_width = frame.depth_height = 0;
  const bool has_colour = depth_only_ != colour_.get();
  double t = 0;
  if (has_colour) {
    const v4l2_pix_format& f = colour_->format();
    s = frame.set_colour_size(f.width, f.height);
    if (s.is_ok() && held_colour_.buffer.error_flag)
      s = Status::error(StatusCode::kCorruptData, "%s: colour buffer %u flagged as broken by the device", uri_.c_str(),
                        held_colour_.buffer.sequence);
    if (s.is_ok() && !is_compressed_format(f.pixelformat) && held_colour_.buffer.data.size() < size_t(f.bytesperline) * f.height)
      s = Status::error(StatusCode::kCorruptData, "%s: colour buffer %u holds %zu bytes, %u x %u expected", uri_.c_str(),
                        held_colour_.buffer.sequence, held_colour_.buffer.data.size(), f.bytesperline, f.height);
    if (s.is_ok()) s = converter_.convert(f, held_colour_.buffer.data, frame.colour(), size_t(f.width) * f.height * 3);
    t = held_colour_.buffer.timestamp;
  }
  if (s.is_ok() && depth_only_) {
    const v4l2_pix_format& f = depth_only_->format();
    const DequeuedBuffer& b = held_depth_.buffer;
    s = frame.set_depth_size(f.width, f.height);
    if (s.is_ok() && b.error_flag)
      s = Status::error(StatusCode::kCorruptData, "%s: depth buffer %u flagged as broken by the device", uri_.c_str(),
                        b.sequence);
    if (s.is_ok() && b.data.size() < size_t(f.bytesperline) * f.height)
      s = Status::error(StatusCode::kCorruptData, "%s: depth buffer %u holds %zu bytes, %u x %u expected", uri_.c_str(),
                        b.sequence, b.data.size(), f.bytesperline, f.height);
    if (s.is_ok()) {
      for (uint32_t y = 0; y < f.height; ++y)  // Z16 / Y16: raw 16-bit units, row by row (stride)
        std::memcpy(frame.depth() + size_t(y) * f.width, b.data.data() + size_t(y) * f.bytesperline, size_t(f.width) * 2);
    }
    if (!has_colour) t = b.timestamp;
  }
  release(*colour_, held_colour_);
  if (depth_) release(*depth_, held_depth_);
  else if (!has_colour) release(*colour_, held_depth_);
  if (!s.is_ok()) return s;
  frame.index = frames_++;
  frame.timestamp = t;
  frame.depth_shift = options_.depth_shift;
  frame.cam2img = k_colour_;
  frame.depth_cam2img = k_depth_;
  frame.axis_align = Eigen::Matrix4d::Identity();
  frame.has_points = false;
  frame.point_count = 0;
  frame.clear_pose();
  return Status::ok();
}

Status V4l2Source::next(Frame& frame, std::chrono::milliseconds timeout) {
  if (!opened_) return Status::error(StatusCode::kFailedPrecondition, "%s: next() before open()", uri_.c_str());
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  Node* nodes[2] = {colour_.get(), depth_.get()};
  for (Node* n : nodes) {
    if (!n) continue;
    const bool was_down = !n->connected();
    Status s = n->ensure_connected(std::chrono::steady_clock::now());
    if (!s.is_ok()) {
      // Hold no buffers across a reconnect; the other node keeps streaming.
      if (n == colour_.get()) held_colour_.valid = false;
      if (n == depth_only_) held_depth_.valid = false;
      return s;
    }
    if (was_down) EP_RETURN_IF_ERROR(on_reconnect(*n));
  }
  const bool has_colour = depth_only_ != colour_.get();
  Held* held_of[2] = {has_colour ? &held_colour_ : &held_depth_, depth_ ? &held_depth_ : nullptr};
  for (;;) {
    // A complete pair (or the single stream) is ready.
    const bool need_colour = has_colour, need_depth = depth_only_ != nullptr;
    if ((!need_colour || held_colour_.valid) && (!need_depth || held_depth_.valid)) {
      if (need_colour && need_depth) {
        const double skew = held_colour_.buffer.timestamp - held_depth_.buffer.timestamp;
        if (std::abs(skew) > options_.max_skew_s) {
          // Give the older one back and wait for its successor.
          ++unmatched_;
          if (skew < 0) release(*colour_, held_colour_);
          else release(*depth_, held_depth_);
          continue;
        }
      }
      return deliver(frame);
    }
    // Dequeue what is ready without blocking; the newest buffer wins.
    bool got = false;
    for (int k = 0; k < 2; ++k) {
      Node* n = nodes[k];
      Held* h = held_of[k];
      if (!n || !h) continue;
      for (;;) {
        DequeuedBuffer b;
        Status s = n->try_dequeue(&b);
        if (s.code() == StatusCode::kTimeout) break;
        if (!s.is_ok()) {
          if (s.code() == StatusCode::kUnavailable) {
            held_colour_.valid = held_depth_.valid = false;
            if (colour_->connected() && depth_ && !depth_->connected()) release(*colour_, held_colour_);
          }
          return s;
        }
        if (h->valid) {
          ++unmatched_;  // a newer buffer replaces the held one
          (void)n->requeue(h->buffer.index);
        }
        h->buffer = b;
        h->valid = true;
        got = true;
      }
    }
    if (got) continue;
    const auto now = std::chrono::steady_clock::now();
    if (now >= deadline)
      return Status::error(StatusCode::kTimeout, "%s: no frame within %lld ms", uri_.c_str(), (long long)timeout.count());
    pollfd fds[2];
    nfds_t count = 0;
    Node* polled[2];
    for (int k = 0; k < 2; ++k) {
      if (!nodes[k] || !held_of[k]) continue;
      fds[count] = {nodes[k]->fd(), POLLIN, 0};
      polled[count++] = nodes[k];
    }
    const int ms = int(std::chrono::duration_cast<std::chrono::milliseconds>(deadline - now).count()) + 1;
    const int r = io_.poll(fds, count, ms);
    if (r < 0 && errno != EINTR) return Status::error(StatusCode::kIoError, "%s: poll: %s", uri_.c_str(), std::strerror(errno));
    for (nfds_t i = 0; r > 0 && i < count; ++i) {
      if (fds[i].revents & (POLLERR | POLLHUP | POLLNVAL)) {
        polled[i]->mark_unplugged(fds[i].revents & POLLHUP ? "poll reported POLLHUP" : "poll reported POLLERR");
        held_colour_.valid = held_depth_.valid = false;
        return Status::error(StatusCode::kUnavailable, "%s: %s was unplugged", uri_.c_str(), polled[i]->path().c_str());
      }
    }
  }
}

namespace {

Expected<NodeConfig> node_config(const SourceUri& u, const std::string& path, bool depth) {
  NodeConfig c;
  c.path = path;
  EP_ASSIGN_OR_RETURN(long long w, u.int_param(depth ? "depth_width" : "width", 640, 16, 8192));
  EP_ASSIGN_OR_RETURN(long long h, u.int_param(depth ? "depth_height" : "height", 480, 16, 8192));
  EP_ASSIGN_OR_RETURN(long long b, u.int_param("buffers", 4, 2, Node::kMaxBuffers));
  EP_ASSIGN_OR_RETURN(c.fps, u.double_param("fps", 0));
  c.width = uint32_t(w);
  c.height = uint32_t(h);
  c.buffers = uint32_t(b);
  const std::string* f = u.param(depth ? "depth_format" : "format");
  if (f) {
    const uint32_t fourcc = parse_fourcc(f->c_str());
    if (!fourcc || is_depth_format(fourcc) != depth)
      return Status::error(StatusCode::kInvalidArgument, "%s: %s=%s is not a %s format (%s)", u.text.c_str(),
                           depth ? "depth_format" : "format", f->c_str(), depth ? "depth" : "colour",
                           depth ? "Z16, Y16" : "YUYV, UYVY, RGB24, BGR24, MJPG");
    c.formats = {fourcc};
  } else if (depth) {
    c.formats.assign(std::begin(kDepthFormats), std::end(kDepthFormats));
  } else {
    // The URI's own node may be a depth camera: colour formats first, depth as a fallback.
    c.formats.assign(std::begin(kColourFormats), std::end(kColourFormats));
    c.formats.insert(c.formats.end(), std::begin(kDepthFormats), std::end(kDepthFormats));
  }
  return c;
}

}  // namespace

Expected<std::unique_ptr<FrameSource>> make_v4l2_source(const SourceUri& u, const SourceOptions&) {
  EP_RETURN_IF_ERROR(u.check_keys({"depth", "width", "height", "depth_width", "depth_height", "format", "depth_format",
                                   "fps", "buffers", "depth_shift", "max_skew_ms", "intrinsics", "depth_intrinsics"}));
  if (u.path.empty())
    return Status::error(StatusCode::kInvalidArgument, "%s: a device path is required (v4l2:/dev/videoN)", u.text.c_str());
  V4l2SourceOptions o;
  EP_ASSIGN_OR_RETURN(o.colour, node_config(u, u.path, false));
  if (const std::string* d = u.param("depth")) {
    EP_ASSIGN_OR_RETURN(NodeConfig dc, node_config(u, *d, true));
    if (!u.param("depth_width")) dc.width = o.colour.width;
    if (!u.param("depth_height")) dc.height = o.colour.height;
    o.depth = dc;
  }
  EP_ASSIGN_OR_RETURN(double shift, u.double_param("depth_shift", 1000));
  EP_ASSIGN_OR_RETURN(double skew_ms, u.double_param("max_skew_ms", 20));
  if (!(shift > 0) || !(skew_ms > 0))
    return Status::error(StatusCode::kInvalidArgument, "%s: depth_shift and max_skew_ms must be positive", u.text.c_str());
  o.depth_shift = float(shift);
  o.max_skew_s = skew_ms / 1000.0;
  if (const std::string* k = u.param("intrinsics")) {
    EP_ASSIGN_OR_RETURN(Eigen::Matrix4d m, read_intrinsics_file(*k));
    o.intrinsics = m;
  }
  if (const std::string* k = u.param("depth_intrinsics")) {
    EP_ASSIGN_OR_RETURN(Eigen::Matrix4d m, read_intrinsics_file(*k));
    o.depth_intrinsics = m;
  }
  return std::unique_ptr<FrameSource>(new V4l2Source(u.text, std::move(o)));
}

std::vector<V4l2NodeDescription> list_v4l2_nodes(V4l2Io& io) {
  std::vector<V4l2NodeDescription> out;
  std::vector<std::string> paths;
  std::error_code ec;
  for (std::filesystem::directory_iterator it("/dev", ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.rfind("video", 0) == 0) paths.push_back(it->path().string());
  }
  // Also the usual node names, opened through the seam (nodes may be hidden from the listing).
  for (int i = 0; i < 16; ++i) paths.push_back("/dev/video" + std::to_string(i));
  std::sort(paths.begin(), paths.end());
  paths.erase(std::unique(paths.begin(), paths.end()), paths.end());
  for (const std::string& p : paths) {
    const int fd = io.open(p.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) continue;
    v4l2_capability cap{};
    if (xioctl(io, fd, VIDIOC_QUERYCAP, &cap) == 0) {
      const uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
      if (caps & V4L2_CAP_VIDEO_CAPTURE) {
        V4l2NodeDescription d;
        d.path = p;
        d.card = reinterpret_cast<const char*>(cap.card);
        d.driver = reinterpret_cast<const char*>(cap.driver);
        for (uint32_t i = 0; i < 32; ++i) {
          v4l2_fmtdesc f{};
          f.index = i;
          f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
          if (xioctl(io, fd, VIDIOC_ENUM_FMT, &f) < 0) break;
          char n[5];
          if (!d.formats.empty()) d.formats += ",";
          d.formats += fourcc_name(f.pixelformat, n);
        }
        out.push_back(std::move(d));
      }
    }
    io.close(fd);
  }
  return out;
}

}  // namespace ep::drivers::v4l2
