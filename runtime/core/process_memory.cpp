#include "embodied/core/process_memory.h"

#include <fcntl.h>
#include <malloc.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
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

void release_freed_heap() { malloc_trim(0); }

uint64_t release_compiler_code() {
  // /proc/self/smaps, read line by line through a fixed buffer: each mapping's header line
  // ("start-end perms offset dev inode path") is followed by its fields, "Anonymous:" among them.
  const int fd = ::open("/proc/self/smaps", O_RDONLY | O_CLOEXEC);
  if (fd < 0) return 0;
  char buf[8192];
  size_t used = 0;
  uintptr_t start = 0, end = 0;
  bool candidate = false;
  uint64_t released = 0;
  auto line = [&](const char* l) {
    unsigned long a = 0, b = 0;
    char perms[8] = {};
    int path_at = 0;
    if (std::sscanf(l, "%lx-%lx %7s %*s %*s %*s %n", &a, &b, perms, &path_at) == 3 && path_at > 0) {
      start = a, end = b;
      // Not writable (no relocated copies to lose) and the compiler's own file.
      candidate = perms[1] != 'w' && std::strstr(l + path_at, "/libLLVM") != nullptr;
      return;
    }
    uint64_t anon = 0;
    if (candidate && std::strncmp(l, "Anonymous:", 10) == 0 && field_bytes(l, "Anonymous", &anon)) {
      if (anon == 0 && madvise(reinterpret_cast<void*>(start), end - start, MADV_DONTNEED) == 0) released += end - start;
      candidate = false;
    }
  };
  for (;;) {
    const ssize_t r = ::read(fd, buf + used, sizeof(buf) - 1 - used);
    if (r <= 0) break;
    used += size_t(r);
    buf[used] = '\0';
    char* from = buf;
    for (char* nl; (nl = std::strchr(from, '\n')) != nullptr; from = nl + 1) {
      *nl = '\0';
      line(from);
    }
    used = size_t(buf + used - from);
    std::memmove(buf, from, used);
    if (used == sizeof(buf) - 1) used = 0;  // a line longer than the buffer: skipped
  }
  ::close(fd);
  return released;
}

}  // namespace ep
