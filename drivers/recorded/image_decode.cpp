#include "embodied/drivers/recorded/image_decode.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <new>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "embodied/core/alloc_stats.h"

namespace ep::drivers {

Status FileBuffer::reserve(size_t bytes) {
  if (bytes <= capacity_) return Status::ok();
  data_.reset(new (std::nothrow) uint8_t[bytes]);
  if (!data_) return Status::error(StatusCode::kOutOfMemory, "file buffer of %zu bytes", bytes);
  capacity_ = bytes;
  size_ = 0;
  return Status::ok();
}

Status FileBuffer::read(const std::string& path) {
  size_ = 0;
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0)
    return Status::error(errno == ENOENT ? StatusCode::kNotFound : StatusCode::kIoError, "%s: %s", path.c_str(),
                         std::strerror(errno));
  size_t got = 0;
  for (;;) {
    if (got == capacity_) {
      char probe;
      const ssize_t extra = ::read(fd, &probe, 1);
      ::close(fd);
      if (extra > 0)
        return Status::error(StatusCode::kCapacityExceeded, "%s is larger than the %zu-byte file buffer sized at open",
                             path.c_str(), capacity_);
      break;
    }
    const ssize_t r = ::read(fd, data_.get() + got, capacity_ - got);
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) {
      const int e = errno;
      ::close(fd);
      return Status::error(StatusCode::kIoError, "%s: %s", path.c_str(), std::strerror(e));
    }
    if (r == 0) {
      ::close(fd);
      break;
    }
    got += size_t(r);
  }
  size_ = got;
  return Status::ok();
}

Expected<size_t> file_size(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0)
    return Status::error(errno == ENOENT ? StatusCode::kNotFound : StatusCode::kIoError, "%s: %s", path.c_str(),
                         std::strerror(errno));
  if (!S_ISREG(st.st_mode)) return Status::error(StatusCode::kIoError, "%s: not a regular file", path.c_str());
  return size_t(st.st_size);
}

Expected<ImageShape> probe_image(const std::string& path) {
  alloc::ScopeGuard codec(alloc::Scope::kCodec);
  try {
    const cv::Mat m = cv::imread(path, cv::IMREAD_UNCHANGED);
    if (m.empty()) {
      if (!file_size(path).has_value()) return Status::error(StatusCode::kNotFound, "%s: no such file", path.c_str());
      return Status::error(StatusCode::kCorruptData, "%s: not a decodable image", path.c_str());
    }
    ImageShape s;
    s.width = uint32_t(m.cols);
    s.height = uint32_t(m.rows);
    s.channels = m.channels();
    s.depth_bits = m.depth() == CV_16U ? 16 : m.depth() == CV_8U ? 8 : 0;
    return s;
  } catch (const cv::Exception& e) {
    return Status::error(StatusCode::kCorruptData, "%s: %s", path.c_str(), e.what());
  }
}

namespace {

// OpenCV 4.6's imdecode(buf, flags, &dst) returns dst even when decoding failed, so failures
// would go unseen; the plain form returns an empty Mat instead. Its output Mat is a codec
// allocation (this function runs in the codec scope) and is copied into the frame's buffer.
Status decode_into(std::span<const uint8_t> bytes, int flags, int type, void* dst, uint32_t width, uint32_t height,
                   const char* kind, const char* what) {
  if (bytes.empty()) return Status::error(StatusCode::kCorruptData, "%s: empty %s file", what, kind);
  alloc::ScopeGuard codec(alloc::Scope::kCodec);
  try {
    const cv::Mat src(1, int(bytes.size()), CV_8U, const_cast<uint8_t*>(bytes.data()));
    const cv::Mat decoded = cv::imdecode(src, flags);
    if (decoded.empty()) return Status::error(StatusCode::kCorruptData, "%s: %s is not a decodable image", what, kind);
    if (decoded.type() != type)
      return Status::error(StatusCode::kCorruptData, "%s: %s has %d channel(s) of %d bits; %s expected", what, kind,
                           decoded.channels(), decoded.depth() == CV_16U ? 16 : 8,
                           type == CV_16UC1 ? "one 16-bit channel" : "8-bit colour");
    if (decoded.cols != int(width) || decoded.rows != int(height))
      return Status::error(StatusCode::kCorruptData, "%s: %s is %dx%d, the sequence's is %ux%u", what, kind,
                           decoded.cols, decoded.rows, width, height);
    cv::Mat out(int(height), int(width), type, dst);
    decoded.copyTo(out);
    return Status::ok();
  } catch (const cv::Exception& e) {
    return Status::error(StatusCode::kCorruptData, "%s: decoding %s: %s", what, kind, e.what());
  }
}

}  // namespace

Status decode_colour(std::span<const uint8_t> bytes, uint8_t* dst, uint32_t width, uint32_t height, const char* what) {
  return decode_into(bytes, cv::IMREAD_COLOR, CV_8UC3, dst, width, height, "colour image", what);
}

Status decode_depth16(std::span<const uint8_t> bytes, uint16_t* dst, uint32_t width, uint32_t height,
                      const char* what) {
  return decode_into(bytes, cv::IMREAD_UNCHANGED, CV_16UC1, dst, width, height, "depth image", what);
}

}  // namespace ep::drivers
