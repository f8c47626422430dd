#include "support/vk_fixture.h"

#include <cstdlib>
#include <cstring>

#include "embodied/core/alloc_stats.h"

namespace ep::test {
namespace {

struct Device {
  std::unique_ptr<vk::Context> ctx;
  std::unique_ptr<vk::KernelCache> kernels;
};

Device& shared() {
  static Device d = [] {
    alloc::register_project_thread();
    Device dev;
    vk::ContextOptions o = vk::options_from_environment();
    auto ctx = vk::Context::create(o);
    if (!ctx) {
      std::fprintf(stderr, "cannot create the test Vulkan device: %s\n", ctx.status().message());
      std::abort();
    }
    dev.ctx = std::move(ctx).value();
    auto kc = vk::KernelCache::create(*dev.ctx);
    if (!kc) {
      std::fprintf(stderr, "cannot create the kernel cache: %s\n", kc.status().message());
      std::abort();
    }
    dev.kernels = std::move(kc).value();
    return dev;
  }();
  return d;
}

}  // namespace

vk::Context& device() { return *shared().ctx; }
vk::KernelCache& kernels() { return *shared().kernels; }

void VkTest::SetUp() { errors_before_ = device().validation_errors(); }
void VkTest::TearDown() {
  EXPECT_EQ(device().validation_errors(), errors_before_) << "Vulkan validation reported errors in this test";
}

SmallBindingDevice::SmallBindingDevice(uint64_t max_binding_bytes) {
  vk::ContextOptions o = vk::options_from_environment();
  o.max_binding_bytes_override = max_binding_bytes;
  auto c = vk::Context::create(o);
  if (!c) {
    error = c.status().message();
    return;
  }
  auto kc = vk::KernelCache::create(**c);
  if (!kc) {
    error = kc.status().message();
    return;
  }
  ctx = std::move(c).value();
  kernels = std::move(kc).value();
}

std::vector<float> random_floats(size_t n, uint32_t seed, float lo, float hi) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> dist(lo, hi);
  std::vector<float> v(n);
  for (float& x : v) x = dist(rng);
  return v;
}

GuardedBuffer::GuardedBuffer(vk::GraphBuilder& g, const char* name, size_t count, const float* init) : count_(count) {
  init_.assign(count + 2 * kGuardFloats, kSentinel);
  if (init) std::memcpy(init_.data() + kGuardFloats, init, count * 4);
  tensor_ = g.tensor(name, init_.size() * 4, vk::MemoryCategory::kState, init_.data());
}

std::vector<float> GuardedBuffer::read(vk::Graph& graph) const {
  std::vector<float> out(count_);
  Status s = graph.download(tensor_, out.data(), count_ * 4, kGuardFloats * 4);
  EXPECT_TRUE(s.is_ok()) << s.message();
  return out;
}

bool GuardedBuffer::guards_intact(vk::Graph& graph) const {
  std::vector<uint32_t> all(init_.size());
  Status s = graph.download(tensor_, all.data(), all.size() * 4);
  if (!s.is_ok()) return false;
  for (size_t i = 0; i < kGuardFloats; ++i) {
    if (all[i] != kSentinel || all[all.size() - 1 - i] != kSentinel) return false;
  }
  return true;
}

}  // namespace ep::test
