#include "embodied/drivers/v4l2/v4l2_node.h"

#include <fcntl.h>
#include <sys/mman.h>

#include <cerrno>
#include <cmath>
#include <cstring>

#include "embodied/core/log.h"
#include "embodied/drivers/v4l2/v4l2_formats.h"

namespace ep::drivers::v4l2 {

Status Node::fail_io(const char* what, int err) {
  const StatusCode code = (err == ENODEV || err == ENXIO || err == EIO) ? StatusCode::kUnavailable
                          : err == ENOENT                               ? StatusCode::kNotFound
                          : err == EBUSY                                ? StatusCode::kUnavailable
                                                                        : StatusCode::kIoError;
  return Status::error(code, "v4l2 %s: %s: %s", config_.path.c_str(), what, std::strerror(err));
}

Status Node::open() {
  close();
  fd_ = io_.open(config_.path.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0) return fail_io("open", errno);
  v4l2_capability cap{};
  if (xioctl(io_, fd_, VIDIOC_QUERYCAP, &cap) < 0) {
    const Status s = fail_io("VIDIOC_QUERYCAP (not a V4L2 device?)", errno);
    close();
    return s;
  }
  std::memcpy(card_, cap.card, sizeof card_ - 1);
  const uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
  if (!(caps & V4L2_CAP_VIDEO_CAPTURE) || !(caps & V4L2_CAP_STREAMING)) {
    close();
    return Status::error(StatusCode::kUnsupported, "v4l2 %s (%s): not a streaming video capture node (caps 0x%08x)",
                         config_.path.c_str(), card_, caps);
  }
  Status s = negotiate();
  if (s.is_ok()) s = map_buffers();
  if (s.is_ok()) {
    v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (xioctl(io_, fd_, VIDIOC_STREAMON, &type) < 0) s = fail_io("VIDIOC_STREAMON", errno);
    else streaming_ = true;
  }
  if (!s.is_ok()) {
    close();
    return s;
  }
  ever_opened_ = true;
  attempts_ = 0;
  backoff_ = kReconnectFirst;
  return Status::ok();
}

Status Node::negotiate() {
  // What the device lists.
  uint32_t listed[64];
  uint32_t n_listed = 0;
  for (uint32_t i = 0; i < 64; ++i) {
    v4l2_fmtdesc d{};
    d.index = i;
    d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (xioctl(io_, fd_, VIDIOC_ENUM_FMT, &d) < 0) break;
    listed[n_listed++] = d.pixelformat;
  }
  char names[160] = "";
  size_t used = 0;
  for (uint32_t i = 0; i < n_listed; ++i) {
    char n[5];
    used += size_t(std::snprintf(names + used, used < sizeof names ? sizeof names - used : 0, "%s%s", i ? "," : "",
                                 fourcc_name(listed[i], n)));
  }
  char refused[96] = "";
  size_t refused_used = 0;
  for (uint32_t want : config_.formats) {
    bool offered = false;
    for (uint32_t i = 0; i < n_listed; ++i) offered = offered || listed[i] == want;
    if (!offered) continue;
    v4l2_format f{};
    f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    f.fmt.pix.width = config_.width;
    f.fmt.pix.height = config_.height;
    f.fmt.pix.pixelformat = want;
    f.fmt.pix.field = V4L2_FIELD_NONE;
    if (xioctl(io_, fd_, VIDIOC_S_FMT, &f) < 0) {
      if (errno == EBUSY || errno == ENODEV) return fail_io("VIDIOC_S_FMT", errno);
    } else if (f.fmt.pix.pixelformat == want && f.fmt.pix.width > 0 && f.fmt.pix.height > 0) {
      format_ = f.fmt.pix;
      if (!is_compressed_format(want)) {
        const uint32_t bpp = want == V4L2_PIX_FMT_RGB24 || want == V4L2_PIX_FMT_BGR24 ? 3 : 2;
        if (format_.bytesperline < format_.width * bpp) format_.bytesperline = format_.width * bpp;
        if (format_.sizeimage < format_.bytesperline * format_.height)
          return Status::error(StatusCode::kCorruptData, "v4l2 %s: sizeimage %u is smaller than %u x %u rows",
                               config_.path.c_str(), format_.sizeimage, format_.bytesperline, format_.height);
      }
      if (format_.width != config_.width || format_.height != config_.height)
        EP_LOG_INFO("v4l2 %s: asked %ux%u, the device gives %ux%u", config_.path.c_str(), config_.width,
                    config_.height, format_.width, format_.height);
      if (config_.fps > 0) {
        v4l2_streamparm p{};
        p.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        p.parm.capture.timeperframe.numerator = 1000;
        p.parm.capture.timeperframe.denominator = uint32_t(std::lround(config_.fps * 1000));
        (void)xioctl(io_, fd_, VIDIOC_S_PARM, &p);  // a fixed-rate device may refuse: not an error
      }
      return Status::ok();
    }
    // The device listed the format but set another one: it refuses it at this size.
    char n[5];
    refused_used += size_t(std::snprintf(refused + refused_used,
                                         refused_used < sizeof refused ? sizeof refused - refused_used : 0, "%s%s",
                                         refused_used ? "," : "", fourcc_name(want, n)));
  }
  char wanted[96] = "";
  size_t w_used = 0;
  for (uint32_t f : config_.formats) {
    char n[5];
    w_used += size_t(std::snprintf(wanted + w_used, w_used < sizeof wanted ? sizeof wanted - w_used : 0, "%s%s",
                                   w_used ? "," : "", fourcc_name(f, n)));
  }
  return Status::error(StatusCode::kUnsupported, "v4l2 %s: no usable format at %ux%u: device offers [%s], refused [%s], usable [%s]",
                       config_.path.c_str(), config_.width, config_.height, names, refused, wanted);
}

Status Node::map_buffers() {
  v4l2_requestbuffers req{};
  req.count = config_.buffers < 2 ? 2 : (config_.buffers > kMaxBuffers ? kMaxBuffers : config_.buffers);
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  if (xioctl(io_, fd_, VIDIOC_REQBUFS, &req) < 0) return fail_io("VIDIOC_REQBUFS", errno);
  if (req.count < 2 || req.count > kMaxBuffers)
    return Status::error(StatusCode::kUnsupported, "v4l2 %s: the device granted %u buffers (2..%u usable)",
                         config_.path.c_str(), req.count, kMaxBuffers);
  n_buffers_ = req.count;
  for (uint32_t i = 0; i < n_buffers_; ++i) {
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = i;
    if (xioctl(io_, fd_, VIDIOC_QUERYBUF, &b) < 0) return fail_io("VIDIOC_QUERYBUF", errno);
    void* p = io_.mmap(b.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, off_t(b.m.offset));
    if (p == MAP_FAILED) return fail_io("mmap", errno);
    maps_[i] = {p, b.length};
    if (xioctl(io_, fd_, VIDIOC_QBUF, &b) < 0) return fail_io("VIDIOC_QBUF", errno);
  }
  return Status::ok();
}

void Node::unmap_buffers() {
  for (uint32_t i = 0; i < kMaxBuffers; ++i) {
    if (maps_[i].addr) io_.munmap(maps_[i].addr, maps_[i].length);
    maps_[i] = {};
  }
  n_buffers_ = 0;
}

void Node::close() {
  if (fd_ >= 0) {
    if (streaming_) {
      v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      (void)xioctl(io_, fd_, VIDIOC_STREAMOFF, &type);
    }
    unmap_buffers();
    if (n_buffers_ == 0) {
      v4l2_requestbuffers req{};
      req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      req.memory = V4L2_MEMORY_MMAP;
      (void)xioctl(io_, fd_, VIDIOC_REQBUFS, &req);  // count 0 frees the driver's buffers
    }
    io_.close(fd_);
  } else {
    unmap_buffers();
  }
  fd_ = -1;
  streaming_ = false;
}

void Node::mark_unplugged(const char* why) {
  if (fd_ < 0) return;
  EP_LOG_WARNING("v4l2 %s: %s; reconnecting with back-off", config_.path.c_str(), why);
  close();
  ++unplugs_;
  backoff_ = kReconnectFirst;
  next_attempt_ = std::chrono::steady_clock::now() + backoff_;
}

Status Node::ensure_connected(std::chrono::steady_clock::time_point now) {
  if (fd_ >= 0) return Status::ok();
  if (ever_opened_ && now < next_attempt_)
    return Status::error(StatusCode::kUnavailable, "v4l2 %s: disconnected; next reconnection attempt in %lld ms",
                         config_.path.c_str(),
                         (long long)std::chrono::duration_cast<std::chrono::milliseconds>(next_attempt_ - now).count());
  ++attempts_;
  const Status s = open();
  if (s.is_ok()) {
    EP_LOG_WARNING("v4l2 %s: reconnected", config_.path.c_str());
    return s;
  }
  next_attempt_ = now + backoff_;
  backoff_ = std::min(backoff_ * 2, kReconnectMax);
  return Status::error(StatusCode::kUnavailable, "v4l2 %s: reconnection attempt %u failed: %s", config_.path.c_str(),
                       attempts_, s.message());
}

Status Node::try_dequeue(DequeuedBuffer* out) {
  if (fd_ < 0) return Status::error(StatusCode::kUnavailable, "v4l2 %s: not connected", config_.path.c_str());
  v4l2_buffer b{};
  b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  b.memory = V4L2_MEMORY_MMAP;
  if (xioctl(io_, fd_, VIDIOC_DQBUF, &b) < 0) {
    const int e = errno;
    if (e == EAGAIN) return Status::error(StatusCode::kTimeout, "v4l2 %s: no buffer ready", config_.path.c_str());
    if (e == ENODEV || e == ENXIO || e == EIO || e == EPIPE) {
      mark_unplugged(std::strerror(e));
      return Status::error(StatusCode::kUnavailable, "v4l2 %s: device gone (%s)", config_.path.c_str(), std::strerror(e));
    }
    return fail_io("VIDIOC_DQBUF", e);
  }
  if (b.index >= n_buffers_) {
    return Status::error(StatusCode::kCorruptData, "v4l2 %s: the driver returned buffer %u of %u", config_.path.c_str(),
                         b.index, n_buffers_);
  }
  out->index = b.index;
  const size_t used = b.bytesused <= maps_[b.index].length ? b.bytesused : maps_[b.index].length;
  out->data = {static_cast<const uint8_t*>(maps_[b.index].addr), used};
  out->timestamp = double(b.timestamp.tv_sec) + double(b.timestamp.tv_usec) * 1e-6;
  out->sequence = b.sequence;
  out->error_flag = (b.flags & V4L2_BUF_FLAG_ERROR) != 0;
  return Status::ok();
}

Status Node::requeue(uint32_t index) {
  if (fd_ < 0) return Status::ok();  // the ring went away with the device
  v4l2_buffer b{};
  b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  b.memory = V4L2_MEMORY_MMAP;
  b.index = index;
  if (xioctl(io_, fd_, VIDIOC_QBUF, &b) < 0) {
    const int e = errno;
    if (e == ENODEV || e == ENXIO || e == EIO) {
      mark_unplugged(std::strerror(e));
      return Status::error(StatusCode::kUnavailable, "v4l2 %s: device gone", config_.path.c_str());
    }
    return fail_io("VIDIOC_QBUF", e);
  }
  return Status::ok();
}

}  // namespace ep::drivers::v4l2
