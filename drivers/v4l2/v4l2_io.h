// The thin system-call seam of the V4L2 driver: every open/ioctl/mmap/poll the driver makes
// goes through a V4l2Io. The default forwards to the C library, which is also what a
// user-space device emulator (LD_PRELOAD) answers in tests; libv4l2's own wrappers are not
// used because they issue raw syscall()s that no interposer sees.
#pragma once

#include <poll.h>
#include <sys/types.h>

#include <cstddef>

namespace ep::drivers::v4l2 {

class V4l2Io {
 public:
  virtual ~V4l2Io() = default;
  virtual int open(const char* path, int flags) = 0;
  virtual int close(int fd) = 0;
  virtual int ioctl(int fd, unsigned long request, void* arg) = 0;  // retried on EINTR by callers
  virtual void* mmap(size_t length, int prot, int flags, int fd, off_t offset) = 0;
  virtual int munmap(void* addr, size_t length) = 0;
  virtual int poll(pollfd* fds, nfds_t count, int timeout_ms) = 0;
};

V4l2Io& system_io();

// ioctl with EINTR retries.
int xioctl(V4l2Io& io, int fd, unsigned long request, void* arg);

}  // namespace ep::drivers::v4l2
