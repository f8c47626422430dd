// HostArena: the one block of host memory the runtime uses after start-up.
//
// Components take their host buffers from it while the runtime starts; seal() then ends the
// start-up phase and every later request fails with kFailedPrecondition. Frame-local scratch
// comes from a separate fixed region that is reset per frame (ScratchMark), never from the heap.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "embodied/core/status.h"

namespace ep {

class HostArena {
 public:
  HostArena() = default;
  ~HostArena();
  HostArena(HostArena&& other) noexcept;
  HostArena& operator=(HostArena&& other) noexcept;
  HostArena(const HostArena&) = delete;
  HostArena& operator=(const HostArena&) = delete;

  // One allocation of `persistent_bytes + scratch_bytes`, zero-filled.
  static Expected<HostArena> create(size_t persistent_bytes, size_t scratch_bytes = 0);

  // Persistent memory: legal only before seal().
  Expected<void*> allocate(size_t bytes, size_t alignment, const char* what);
  template <typename T>
  Expected<std::span<T>> allocate_array(size_t count, const char* what) {
    auto p = allocate(count * sizeof(T), alignof(T) < 16 ? 16 : alignof(T), what);
    if (!p) return p.status();
    return std::span<T>(static_cast<T*>(*p), count);
  }

  // Scratch memory: legal at any time, released back to a mark.
  struct ScratchMark {
    size_t offset;
  };
  ScratchMark scratch_mark() const { return {scratch_used_}; }
  void scratch_release(ScratchMark mark) { scratch_used_ = mark.offset; }
  Expected<void*> scratch(size_t bytes, size_t alignment, const char* what);

  void seal() { sealed_ = true; }
  bool sealed() const { return sealed_; }

  size_t persistent_capacity() const { return persistent_capacity_; }
  size_t persistent_used() const { return persistent_used_; }
  size_t scratch_capacity() const { return scratch_capacity_; }
  size_t scratch_high_water() const { return scratch_high_water_; }
  size_t total_bytes() const { return persistent_capacity_ + scratch_capacity_; }

 private:
  void release();
  uint8_t* base_ = nullptr;
  size_t persistent_capacity_ = 0;
  size_t persistent_used_ = 0;
  size_t scratch_capacity_ = 0;
  size_t scratch_used_ = 0;
  size_t scratch_high_water_ = 0;
  bool sealed_ = false;
};

}  // namespace ep
