// Accounting of heap allocations by who asked for them.
//
// The runtime promises no heap allocation in the frame loop. To prove it, binaries that link
// ep_alloc_hooks interpose malloc and the global operator new and report each call here. Each
// call is attributed to a scope on the calling thread:
//   - kProject: a thread the project registered (main, capture, inference threads), outside any
//     driver or codec call;
//   - kDriver:  inside a Vulkan call the runtime makes (Mesa may allocate per vkQueueSubmit), or
//     on a thread the project did not create (the driver's own worker threads);
//   - kCodec:   inside an image decode/encode (libjpeg allocates per decode).
// Only kProject counts against the promise; the others are reported per frame, not asserted.
#pragma once

#include <cstddef>
#include <cstdint>

namespace ep::alloc {

enum class Scope : uint8_t { kUnregistered = 0, kProject, kDriver, kCodec };

struct Counts {
  uint64_t project_new = 0;     // global operator new on project threads
  uint64_t project_malloc = 0;  // malloc/calloc/realloc/aligned allocs on project threads
  uint64_t driver = 0;          // any allocation in driver scope or on foreign threads
  uint64_t codec = 0;           // any allocation in codec scope
  uint64_t project() const { return project_new + project_malloc; }
};

// Marks the calling thread as one of the project's (its allocations count as kProject).
void register_project_thread();

// True when the interposers are linked into this binary (otherwise counts stay zero).
bool hooks_installed();

Counts snapshot();
Counts difference(const Counts& later, const Counts& earlier);

// RAII: attributes the calling thread's allocations to `scope` until destroyed.
class ScopeGuard {
 public:
  explicit ScopeGuard(Scope scope);
  ~ScopeGuard();
  ScopeGuard(const ScopeGuard&) = delete;
  ScopeGuard& operator=(const ScopeGuard&) = delete;

 private:
  Scope previous_;
};

// Called by the interposers only.
enum class Kind : uint8_t { kNew, kMalloc };
void record(Kind kind);
void mark_hooks_installed();

}  // namespace ep::alloc
