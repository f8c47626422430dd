#include "embodied/core/process_memory.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstring>

namespace ep {
namespace {

// The value in kB after "key:" in `text`, as bytes; false when the key is absent.
bool field_bytes(const char* text, const char* key, uint64_t* out) {
  const size_t n = std::strlen(key);
  for (const char* p = text; (p = std::strstr(p, key)) != nullptr; p += n) {
    if (p != text && p[-1] != '\n') continue;
    const char* q = p + n;
    if (*q != ':') continue;
    ++q;
    while (*q == ' ' || *q == '\t') ++q;
    uint64_t v = 0;
    bool digits = false;
    while (*q >= '0' && *q <= '9') v = v * 10 + uint64_t(*q++ - '0'), digits = true;
    if (!digits) return false;
    *out = v * 1024;  // the kernel reports kB
    return true;
  }
  return false;
}

}  // namespace

Expected<ProcessMemory> read_process_memory() {
  char text[4096];
  const int fd = ::open("/proc/self/status", O_RDONLY | O_CLOEXEC);
  if (fd < 0) return Status(StatusCode::kIoError, "cannot open /proc/self/status");
  size_t used = 0;
  for (;;) {
    const ssize_t r = ::read(fd, text + used, sizeof(text) - 1 - used);
    if (r <= 0) break;
    used += size_t(r);
    if (used == sizeof(text) - 1) break;
  }
  ::close(fd);
  text[used] = '\0';
  ProcessMemory m;
  if (!field_bytes(text, "VmRSS", &m.rss_bytes) || !field_bytes(text, "VmHWM", &m.peak_rss_bytes)) {
    return Status(StatusCode::kCorruptData, "/proc/self/status has no VmRSS / VmHWM");
  }
  return m;
}

Expected<uint64_t> file_bytes(const char* path) {
  struct stat st;
  if (::stat(path, &st) != 0) return Status::error(StatusCode::kIoError, "cannot stat '%s'", path);
  return uint64_t(st.st_size);
}

}  // namespace ep
