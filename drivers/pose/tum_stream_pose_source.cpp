#include "embodied/drivers/pose/tum_stream_pose_source.h"

#include <fcntl.h>
#include <poll.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "embodied/core/alloc_stats.h"
#include "embodied/core/log.h"
#include "embodied/drivers/pose/convention.h"
#include "embodied/drivers/pose/pose_validation.h"
#include "embodied/drivers/recorded/text_numbers.h"

namespace ep::drivers {

TumStreamPoseSource::TumStreamPoseSource(std::string path, PoseConvention convention, size_t capacity)
    : path_(std::move(path)), describe_("tum:" + path_), convention_(convention), ring_(capacity ? capacity : 1) {}

TumStreamPoseSource::~TumStreamPoseSource() {
  stop();
  if (owns_fd_ && fd_ >= 0) ::close(fd_);
}

void TumStreamPoseSource::stop() {
  stop_ = true;
  if (reader_.joinable()) reader_.join();
}

Status TumStreamPoseSource::open() {
  if (path_ == "-") {
    fd_ = STDIN_FILENO;
  } else {
    // O_NONBLOCK so opening a pipe with no writer yet does not block start-up.
    fd_ = ::open(path_.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd_ < 0)
      return Status::error(errno == ENOENT ? StatusCode::kNotFound : StatusCode::kIoError, "pose stream %s: %s",
                           path_.c_str(), std::strerror(errno));
    owns_fd_ = true;
  }
  reader_ = std::thread([this] { reader_loop(); });
  return Status::ok();
}

void TumStreamPoseSource::handle_line(const char* line, size_t length) {
  std::string_view l(line, length);
  if (text::is_blank_or_comment(l)) return;
  TumPose p;
  const Status s = parse_tum_line(l, describe_.c_str(), size_t(accepted_ + rejected_ + 1), &p);
  std::lock_guard<std::mutex> lock(mutex_);
  const bool in_order = count_ == 0 || p.timestamp > ring_[(head_ + ring_.size() - 1) % ring_.size()].timestamp;
  if (!s.is_ok() || !in_order) {
    ++rejected_;
    EP_LOG_WARNING("%s", s.is_ok() ? "pose stream: a timestamp went backwards; line skipped" : s.message());
    return;
  }
  ring_[head_] = p;
  head_ = (head_ + 1) % ring_.size();
  if (count_ < ring_.size()) ++count_;
  ++accepted_;
  arrived_.notify_all();
}

void TumStreamPoseSource::reader_loop() {
  alloc::register_project_thread();
  char buf[1024];
  size_t used = 0;
  bool overlong = false;
  while (!stop_) {
    pollfd p{fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, 50);
    if (r < 0 && errno != EINTR) break;
    if (r <= 0) continue;
    const ssize_t n = ::read(fd_, buf + used, sizeof buf - used);
    if (n < 0 && (errno == EAGAIN || errno == EINTR)) continue;
    if (n < 0) break;
    if (n == 0) {
      if (!owns_fd_) break;  // stdin closed: the stream ended
      // A named pipe without a writer (the robot may restart it) or a file that may grow.
      ::usleep(20000);
      continue;
    }
    used += size_t(n);
    size_t start = 0;
    for (size_t i = 0; i < used; ++i) {
      if (buf[i] != '\n') continue;
      if (!overlong) handle_line(buf + start, i - start);
      overlong = false;
      start = i + 1;
    }
    std::memmove(buf, buf + start, used - start);
    used -= start;
    if (used == sizeof buf) {  // a line longer than the buffer: drop it
      overlong = true;
      used = 0;
      ++rejected_;
    }
  }
  if (used && !overlong) handle_line(buf, used);
  std::lock_guard<std::mutex> lock(mutex_);
  ended_ = true;
  arrived_.notify_all();
}

bool TumStreamPoseSource::find_bracket(double t, TumPose* a, TumPose* b) const {
  const size_t n = ring_.size();
  const size_t oldest = (head_ + n - count_) % n;
  for (size_t k = 0; k < count_; ++k) {
    const TumPose& p = ring_[(oldest + k) % n];
    if (p.timestamp >= t) {
      *b = p;
      *a = k == 0 ? p : ring_[(oldest + k - 1) % n];
      return k > 0 || p.timestamp == t;
    }
  }
  return false;
}

Expected<PoseSample> TumStreamPoseSource::pose_at(double timestamp, uint64_t, std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  const auto newest = [this] { return ring_[(head_ + ring_.size() - 1) % ring_.size()].timestamp; };
  arrived_.wait_for(lock, timeout, [&] { return ended_ || (count_ > 0 && newest() >= timestamp); });
  if (count_ == 0)
    return Status::error(ended_ ? StatusCode::kNotFound : StatusCode::kTimeout, "%s: no pose received yet",
                         describe_.c_str());
  if (newest() < timestamp)
    return Status::error(ended_ ? StatusCode::kNotFound : StatusCode::kTimeout,
                         "%s: newest pose %.6f is older than frame time %.6f", describe_.c_str(), newest(), timestamp);
  TumPose a, b;
  if (!find_bracket(timestamp, &a, &b))
    return Status::error(StatusCode::kNotFound, "%s: frame time %.6f is older than the oldest kept pose",
                         describe_.c_str(), timestamp);
  lock.unlock();
  PoseSample s;
  s.cam2global = to_camera_pose(tum_to_matrix(interpolate_pair(a, b, timestamp)), convention_);
  EP_RETURN_IF_ERROR(validate_pose(s.cam2global, "stream pose"));
  return s;
}

}  // namespace ep::drivers
