// Shared Vulkan device for a test binary (lavapipe in tests: EP_VK_DEVICE=llvmpipe, validation
// on when installed), and a fixture that fails a test on any validation error it caused.
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <memory>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "embodied/vk/context.h"
#include "embodied/vk/graph.h"
#include "embodied/vk/kernel_cache.h"

namespace ep::test {

vk::Context& device();
vk::KernelCache& kernels();

class VkTest : public ::testing::Test {
 protected:
  void SetUp() override;
  void TearDown() override;

 private:
  uint64_t errors_before_ = 0;
};

// A device of its own whose bindings pretend to stop at `max_binding_bytes`, for the ops that
// split what does not fit one binding; ok() is false (the reason in `error`) when it cannot be made.
struct SmallBindingDevice {
  explicit SmallBindingDevice(uint64_t max_binding_bytes);
  bool ok() const { return ctx && kernels; }
  std::unique_ptr<vk::Context> ctx;
  std::unique_ptr<vk::KernelCache> kernels;
  std::string error;
};

std::vector<float> random_floats(size_t n, uint32_t seed, float lo = -1.f, float hi = 1.f);

// A float buffer with guard words before and after the payload: ops write through view(), and
// guards_intact() says whether anything outside [0, count) was touched.
class GuardedBuffer {
 public:
  static constexpr uint32_t kGuardFloats = 64;   // 256 bytes: keeps the payload offset aligned
  static constexpr uint32_t kSentinel = 0x7fa5a5a5u;  // a NaN pattern no op writes by accident

  GuardedBuffer() = default;
  GuardedBuffer(vk::GraphBuilder& g, const char* name, size_t count, const float* init = nullptr);
  vk::View view() const { return vk::View(tensor_, kGuardFloats * 4); }
  vk::TensorId tensor() const { return tensor_; }
  size_t count() const { return count_; }
  // After build(): reads the payload; checks the guards.
  std::vector<float> read(vk::Graph& graph) const;
  bool guards_intact(vk::Graph& graph) const;

 private:
  vk::TensorId tensor_ = vk::kNoTensor;
  size_t count_ = 0;
  std::vector<uint32_t> init_;
};

}  // namespace ep::test
