#include "embodied/drivers/v4l2/v4l2_formats.h"

#include <libv4l-plugin.h>
#include <libv4lconvert.h>
#include <unistd.h>

#include <cstring>

#include "embodied/core/alloc_stats.h"

namespace ep::drivers::v4l2 {

bool is_depth_format(uint32_t f) { return f == V4L2_PIX_FMT_Z16 || f == V4L2_PIX_FMT_Y16; }
bool is_compressed_format(uint32_t f) { return f == V4L2_PIX_FMT_MJPEG || f == V4L2_PIX_FMT_JPEG; }

const char* fourcc_name(uint32_t f, char* buf) {
  for (int i = 0; i < 4; ++i) {
    const char c = char((f >> (8 * i)) & 0xff);
    buf[i] = (c >= 32 && c < 127) ? c : '?';
  }
  buf[4] = 0;
  for (int i = 3; i > 0 && buf[i] == ' '; --i) buf[i] = 0;
  return buf;
}

uint32_t parse_fourcc(const char* name) {
  struct Named {
    const char* name;
    uint32_t fourcc;
  };
  static constexpr Named kNames[] = {{"YUYV", V4L2_PIX_FMT_YUYV},  {"UYVY", V4L2_PIX_FMT_UYVY},
                                     {"RGB24", V4L2_PIX_FMT_RGB24}, {"RGB3", V4L2_PIX_FMT_RGB24},
                                     {"BGR24", V4L2_PIX_FMT_BGR24}, {"BGR3", V4L2_PIX_FMT_BGR24},
                                     {"MJPG", V4L2_PIX_FMT_MJPEG},  {"MJPEG", V4L2_PIX_FMT_MJPEG},
                                     {"JPEG", V4L2_PIX_FMT_JPEG},   {"Z16", V4L2_PIX_FMT_Z16},
                                     {"Y16", V4L2_PIX_FMT_Y16}};
  for (const Named& n : kNames)
    if (!std::strcmp(name, n.name)) return n.fourcc;
  return 0;
}

namespace {

// libv4lconvert's device calls, routed through the seam so an emulator sees them too.
int seam_ioctl(void* priv, int fd, unsigned long request, void* arg) {
  return xioctl(*static_cast<V4l2Io*>(priv), fd, request, arg);
}
ssize_t seam_read(void*, int fd, void* buffer, size_t n) { return ::read(fd, buffer, n); }
ssize_t seam_write(void*, int fd, const void* buffer, size_t n) { return ::write(fd, buffer, n); }
void seam_close(void*) {}

const libv4l_dev_ops* seam_ops() {
  static const libv4l_dev_ops ops = [] {
    libv4l_dev_ops o{};
    o.close = seam_close;
    o.ioctl = seam_ioctl;
    o.read = seam_read;
    o.write = seam_write;
    return o;
  }();
  return &ops;
}

}  // namespace

ColourConverter::~ColourConverter() { destroy(); }

Status ColourConverter::create(V4l2Io& io, int fd) {
  destroy();
  io_ = &io;
  alloc::ScopeGuard driver(alloc::Scope::kDriver);
  data_ = v4lconvert_create_with_dev_ops(fd, io_, seam_ops());
  if (!data_) return Status::error(StatusCode::kUnsupported, "libv4lconvert could not be set up for this device");
  return Status::ok();
}

void ColourConverter::destroy() {
  if (data_) {
    alloc::ScopeGuard driver(alloc::Scope::kDriver);
    v4lconvert_destroy(data_);
  }
  data_ = nullptr;
}

Status ColourConverter::convert(const v4l2_pix_format& src_format, std::span<const uint8_t> src, uint8_t* dst,
                                size_t dst_bytes) {
  if (!data_) return Status::error(StatusCode::kFailedPrecondition, "colour converter not created");
  v4l2_format s{};
  s.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  s.fmt.pix = src_format;
  v4l2_format d = s;
  d.fmt.pix.pixelformat = V4L2_PIX_FMT_BGR24;
  d.fmt.pix.bytesperline = src_format.width * 3;
  d.fmt.pix.sizeimage = src_format.width * src_format.height * 3;
  if (dst_bytes < d.fmt.pix.sizeimage)
    return Status::error(StatusCode::kCapacityExceeded, "BGR destination of %zu bytes for %ux%u", dst_bytes,
                         src_format.width, src_format.height);
  // MJPEG decoding allocates inside libjpeg: attributed to the codec scope.
  alloc::ScopeGuard codec(alloc::Scope::kCodec);
  const int n = v4lconvert_convert(data_, &s, &d, const_cast<uint8_t*>(src.data()), int(src.size()), dst,
                                   int(dst_bytes));
  if (n < int(d.fmt.pix.sizeimage)) {
    char name[5];
    return Status::error(StatusCode::kCorruptData, "converting %s %ux%u (%zu bytes) to BGR failed: %s",
                         fourcc_name(src_format.pixelformat, name), src_format.width, src_format.height, src.size(),
                         v4lconvert_get_error_message(data_));
  }
  return Status::ok();
}

}  // namespace ep::drivers::v4l2
