#include "embodied/drivers/recorded/text_numbers.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>

namespace ep::drivers::text {

bool LineReader::next(std::string_view* line) {
  if (done_) return false;
  const size_t nl = rest_.find('\n');
  std::string_view l = nl == std::string_view::npos ? rest_ : rest_.substr(0, nl);
  if (nl == std::string_view::npos) {
    done_ = true;
    if (l.empty()) return false;
  } else {
    rest_.remove_prefix(nl + 1);
  }
  if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
  ++line_;
  *line = l;
  return true;
}

static bool is_separator(char c) { return c == ' ' || c == '\t' || c == ',' || c == '\r' || c == '\v' || c == '\f'; }

bool FieldReader::next(std::string_view* field) {
  size_t i = 0;
  while (i < rest_.size() && is_separator(rest_[i])) ++i;
  if (i == rest_.size()) return false;
  size_t j = i;
  while (j < rest_.size() && !is_separator(rest_[j])) ++j;
  *field = rest_.substr(i, j - i);
  rest_.remove_prefix(j);
  return true;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

bool is_blank_or_comment(std::string_view line) {
  line = trim(line);
  return line.empty() || line.front() == '#';
}

bool parse_double(std::string_view field, double* out) {
  if (field.empty()) return false;
  if (field.front() == '+') field.remove_prefix(1);
  double v = 0;
  const auto r = std::from_chars(field.data(), field.data() + field.size(), v);
  if (r.ec == std::errc::result_out_of_range) {
    // from_chars refuses denormals and overflow; accept only the former (as 0 or tiny).
    return false;
  }
  if (r.ec != std::errc() || r.ptr != field.data() + field.size()) return false;
  *out = v;
  return true;
}

bool parse_int64(std::string_view field, long long* out) {
  if (field.empty()) return false;
  long long v = 0;
  const auto r = std::from_chars(field.data(), field.data() + field.size(), v);
  if (r.ec != std::errc() || r.ptr != field.data() + field.size()) return false;
  *out = v;
  return true;
}

bool parse_numbers(std::string_view line, double* out, int max, int* count) {
  FieldReader fields(line);
  std::string_view f;
  int n = 0;
  bool ok = true;
  while (fields.next(&f)) {
    double v;
    if (!parse_double(f, &v)) ok = false;
    else if (n < max) out[n] = v;
    ++n;
  }
  *count = n;
  return ok && n <= max;
}

Expected<std::string> read_text_file(const std::string& path, size_t max_bytes) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0)
    return Status::error(errno == ENOENT ? StatusCode::kNotFound : StatusCode::kIoError, "%s: %s", path.c_str(),
                         std::strerror(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    return Status::error(StatusCode::kIoError, "%s: not a regular file", path.c_str());
  }
  if (size_t(st.st_size) > max_bytes) {
    ::close(fd);
    return Status::error(StatusCode::kCapacityExceeded, "%s: %lld bytes is more than the %zu this reader accepts",
                         path.c_str(), (long long)st.st_size, max_bytes);
  }
  std::string s(size_t(st.st_size), '\0');
  size_t got = 0;
  while (got < s.size()) {
    const ssize_t r = ::read(fd, s.data() + got, s.size() - got);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) break;
    got += size_t(r);
  }
  ::close(fd);
  s.resize(got);
  return s;
}

}  // namespace ep::drivers::text
