// Interposers for malloc and the global operator new. Linked (as an object library) only into
// binaries that report allocation counts: the tests, the benchmarks and the embodied tool.
// They forward to glibc's __libc_* entry points; Debian 12's glibc has no malloc hooks.
#include <cerrno>
#include <cstddef>
#include <cstdlib>
#include <new>

#include "embodied/core/alloc_stats.h"

extern "C" {
void* __libc_malloc(size_t);
void* __libc_calloc(size_t, size_t);
void* __libc_realloc(void*, size_t);
void* __libc_memalign(size_t, size_t);
void __libc_free(void*);
}

namespace {
using ep::alloc::Kind;
struct Installer {
  Installer() { ep::alloc::mark_hooks_installed(); }
} g_installer;

void* aligned(size_t align, size_t size) {
  if (align < sizeof(void*)) align = sizeof(void*);
  return __libc_memalign(align, size);
}
void* new_impl(size_t size) {
  ep::alloc::record(Kind::kNew);
  void* p = __libc_malloc(size ? size : 1);
  if (!p) throw std::bad_alloc();
  return p;
}
void* new_aligned_impl(size_t size, std::align_val_t al) {
  ep::alloc::record(Kind::kNew);
  void* p = aligned(static_cast<size_t>(al), size ? size : 1);
  if (!p) throw std::bad_alloc();
  return p;
}
}  // namespace

extern "C" {
void* malloc(size_t size) {
  ep::alloc::record(Kind::kMalloc);
  return __libc_malloc(size);
}
void* calloc(size_t n, size_t size) {
  ep::alloc::record(Kind::kMalloc);
  return __libc_calloc(n, size);
}
void* realloc(void* p, size_t size) {
  ep::alloc::record(Kind::kMalloc);
  return __libc_realloc(p, size);
}
void free(void* p) { __libc_free(p); }
void* memalign(size_t align, size_t size) {
  ep::alloc::record(Kind::kMalloc);
  return __libc_memalign(align, size);
}
void* aligned_alloc(size_t align, size_t size) {
  ep::alloc::record(Kind::kMalloc);
  return aligned(align, size);
}
int posix_memalign(void** out, size_t align, size_t size) {
  ep::alloc::record(Kind::kMalloc);
  void* p = aligned(align, size);
  if (!p) return ENOMEM;
  *out = p;
  return 0;
}
}

void* operator new(size_t size) { return new_impl(size); }
void* operator new[](size_t size) { return new_impl(size); }
void* operator new(size_t size, const std::nothrow_t&) noexcept {
  ep::alloc::record(Kind::kNew);
  return __libc_malloc(size ? size : 1);
}
void* operator new[](size_t size, const std::nothrow_t&) noexcept {
  ep::alloc::record(Kind::kNew);
  return __libc_malloc(size ? size : 1);
}
void* operator new(size_t size, std::align_val_t al) { return new_aligned_impl(size, al); }
void* operator new[](size_t size, std::align_val_t al) { return new_aligned_impl(size, al); }
void operator delete(void* p) noexcept { __libc_free(p); }
void operator delete[](void* p) noexcept { __libc_free(p); }
void operator delete(void* p, size_t) noexcept { __libc_free(p); }
void operator delete[](void* p, size_t) noexcept { __libc_free(p); }
void operator delete(void* p, std::align_val_t) noexcept { __libc_free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { __libc_free(p); }
void operator delete(void* p, size_t, std::align_val_t) noexcept { __libc_free(p); }
void operator delete[](void* p, size_t, std::align_val_t) noexcept { __libc_free(p); }
