#include "embodied/core/alloc_stats.h"

#include <atomic>

namespace ep::alloc {
namespace {

std::atomic<uint64_t> g_project_new{0};
std::atomic<uint64_t> g_project_malloc{0};
std::atomic<uint64_t> g_driver{0};
std::atomic<uint64_t> g_codec{0};
std::atomic<bool> g_installed{false};

// initial-exec TLS: reading it never allocates, so it is safe inside malloc.
thread_local Scope t_scope __attribute__((tls_model("initial-exec"))) = Scope::kUnregistered;
thread_local bool t_registered __attribute__((tls_model("initial-exec"))) = false;

}  // namespace

void register_project_thread() {
  t_registered = true;
  if (t_scope == Scope::kUnregistered) t_scope = Scope::kProject;
}

bool hooks_installed() { return g_installed.load(std::memory_order_relaxed); }
void mark_hooks_installed() { g_installed.store(true, std::memory_order_relaxed); }

Counts snapshot() {
  Counts c;
  c.project_new = g_project_new.load(std::memory_order_relaxed);
  c.project_malloc = g_project_malloc.load(std::memory_order_relaxed);
  c.driver = g_driver.load(std::memory_order_relaxed);
  c.codec = g_codec.load(std::memory_order_relaxed);
  return c;
}

Counts difference(const Counts& later, const Counts& earlier) {
  Counts d;
  d.project_new = later.project_new - earlier.project_new;
  d.project_malloc = later.project_malloc - earlier.project_malloc;
  d.driver = later.driver - earlier.driver;
  d.codec = later.codec - earlier.codec;
  return d;
}

ScopeGuard::ScopeGuard(Scope scope) : previous_(t_scope) { t_scope = scope; }
ScopeGuard::~ScopeGuard() { t_scope = previous_; }

void record(Kind kind) {
  const Scope s = t_scope;
  if (s == Scope::kProject && t_registered) {
    (kind == Kind::kNew ? g_project_new : g_project_malloc).fetch_add(1, std::memory_order_relaxed);
  } else if (s == Scope::kCodec) {
    g_codec.fetch_add(1, std::memory_order_relaxed);
  } else {
    g_driver.fetch_add(1, std::memory_order_relaxed);
  }
}

}  // namespace ep::alloc
