#include "embodied/core/host_arena.h"

#include <cstdlib>
#include <cstring>

namespace ep {
namespace {
constexpr size_t kBaseAlignment = 64;
size_t align_up(size_t v, size_t a) { return (v + a - 1) / a * a; }
}  // namespace

HostArena::~HostArena() { release(); }

HostArena::HostArena(HostArena&& o) noexcept { *this = std::move(o); }

HostArena& HostArena::operator=(HostArena&& o) noexcept {
  if (this != &o) {
    release();
    base_ = o.base_;
    persistent_capacity_ = o.persistent_capacity_;
    persistent_used_ = o.persistent_used_;
    scratch_capacity_ = o.scratch_capacity_;
    scratch_used_ = o.scratch_used_;
    scratch_high_water_ = o.scratch_high_water_;
    sealed_ = o.sealed_;
    o.base_ = nullptr;
    o.persistent_capacity_ = o.persistent_used_ = 0;
    o.scratch_capacity_ = o.scratch_used_ = o.scratch_high_water_ = 0;
  }
  return *this;
}

void HostArena::release() {
  std::free(base_);
  base_ = nullptr;
}

Expected<HostArena> HostArena::create(size_t persistent_bytes, size_t scratch_bytes) {
  HostArena arena;
  arena.persistent_capacity_ = align_up(persistent_bytes, kBaseAlignment);
  arena.scratch_capacity_ = align_up(scratch_bytes, kBaseAlignment);
  const size_t total = arena.persistent_capacity_ + arena.scratch_capacity_;
  if (total > 0) {
    arena.base_ = static_cast<uint8_t*>(std::aligned_alloc(kBaseAlignment, total));
    if (!arena.base_) {
      return Status::error(StatusCode::kOutOfMemory, "host arena: cannot allocate %zu bytes", total);
    }
    std::memset(arena.base_, 0, total);
  }
  return arena;
}

Expected<void*> HostArena::allocate(size_t bytes, size_t alignment, const char* what) {
  if (sealed_) {
    return Status::error(StatusCode::kFailedPrecondition,
                         "host arena: allocation of %zu bytes for '%s' after start-up", bytes, what);
  }
  const size_t offset = align_up(persistent_used_, alignment);
  if (offset + bytes > persistent_capacity_) {
    return Status::error(StatusCode::kCapacityExceeded,
                         "host arena: '%s' needs %zu bytes, %zu of %zu left", what, bytes,
                         persistent_capacity_ - persistent_used_, persistent_capacity_);
  }
  persistent_used_ = offset + bytes;
  return static_cast<void*>(base_ + offset);
}

Expected<void*> HostArena::scratch(size_t bytes, size_t alignment, const char* what) {
  const size_t offset = align_up(scratch_used_, alignment);
  if (offset + bytes > scratch_capacity_) {
    return Status::error(StatusCode::kCapacityExceeded,
                         "host scratch: '%s' needs %zu bytes, %zu of %zu left", what, bytes,
                         scratch_capacity_ - scratch_used_, scratch_capacity_);
  }
  scratch_used_ = offset + bytes;
  if (scratch_used_ > scratch_high_water_) scratch_high_water_ = scratch_used_;
  return static_cast<void*>(base_ + persistent_capacity_ + offset);
}

}  // namespace ep
