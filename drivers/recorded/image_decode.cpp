#include "embodied/drivers/recorded/image_decode.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <new>

#include "embodied/core/alloc_stats.h"
#include "embodied/io/image_codec.h"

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
  EP_ASSIGN_OR_RETURN(size_t bytes, file_size(path));
  FileBuffer file;
  EP_RETURN_IF_ERROR(file.reserve(bytes + 1));
  EP_RETURN_IF_ERROR(file.read(path));
  std::span<const uint8_t> head = file.bytes();
  alloc::ScopeGuard codec(alloc::Scope::kCodec);
  EP_ASSIGN_OR_RETURN(io::ImageInfo info, io::read_image_info(head, path.c_str()));
  ImageShape s;
  s.width = info.width;
  s.height = info.height;
  s.channels = info.channels;
  s.depth_bits = info.depth_bits;
  return s;
}

Status decode_colour(std::span<const uint8_t> bytes, uint8_t* dst, uint32_t width, uint32_t height, const char* what) {
  alloc::ScopeGuard codec(alloc::Scope::kCodec);
  return io::decode_bgr8(bytes, dst, width, height, what);
}

Status decode_depth16(std::span<const uint8_t> bytes, uint16_t* dst, uint32_t width, uint32_t height,
                      const char* what) {
  alloc::ScopeGuard codec(alloc::Scope::kCodec);
  return io::decode_grey16(bytes, dst, width, height, what);
}

}  // namespace ep::drivers
