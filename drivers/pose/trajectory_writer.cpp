#include "embodied/drivers/pose/trajectory_writer.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "embodied/drivers/pose/tum_trajectory.h"

namespace ep::drivers {

TrajectoryWriter::~TrajectoryWriter() { (void)close(); }

Status TrajectoryWriter::open(const std::string& path) {
  EP_RETURN_IF_ERROR(close());
  if (path == "-") {
    fd_ = STDOUT_FILENO;
    own_ = false;
  } else {
    fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd_ < 0) return Status::error(StatusCode::kIoError, "cannot write '%s': %s", path.c_str(), std::strerror(errno));
    own_ = true;
  }
  path_ = path;
  poses_ = 0;
  static const char kHeader[] = "# timestamp tx ty tz qx qy qz qw (camera to world)\n";
  return write_all(kHeader, sizeof(kHeader) - 1);
}

Status TrajectoryWriter::write_all(const char* data, size_t bytes) {
  if (fd_ < 0) return Status(StatusCode::kFailedPrecondition, "trajectory file not open");
  while (bytes > 0) {
    const ssize_t n = ::write(fd_, data, bytes);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return Status::error(StatusCode::kIoError, "writing '%s' failed: %s", path_.c_str(), std::strerror(errno));
    data += n;
    bytes -= size_t(n);
  }
  return Status::ok();
}

Status TrajectoryWriter::write_pose(double timestamp, const Eigen::Matrix4d& cam2world) {
  char line[192];
  const size_t n = format_tum_line(timestamp, cam2world, line);
  if (n == 0) return Status(StatusCode::kInternal, "a trajectory line did not fit its buffer");
  EP_RETURN_IF_ERROR(write_all(line, n));
  ++poses_;
  return Status::ok();
}

Status TrajectoryWriter::write_missing(uint64_t frame, double timestamp, const char* reason) {
  char line[320];
  int n = std::snprintf(line, sizeof line, "# frame %llu at %.6f: no pose (%s)\n", (unsigned long long)frame, timestamp,
                        reason);
  if (n < 0) return Status(StatusCode::kInternal, "formatting a trajectory comment failed");
  if (size_t(n) >= sizeof line) {  // a long reason: cut, keep the newline
    n = int(sizeof line) - 1;
    line[n - 1] = '\n';
  }
  for (int i = 0; i < n - 1; ++i)
    if (line[i] == '\n') line[i] = ' ';  // one comment line, whatever the reason holds
  return write_all(line, size_t(n));
}

Status TrajectoryWriter::close() {
  if (fd_ < 0) return Status::ok();
  const int fd = fd_;
  fd_ = -1;
  if (own_ && ::close(fd) != 0) return Status::error(StatusCode::kIoError, "closing '%s' failed", path_.c_str());
  return Status::ok();
}

}  // namespace ep::drivers
