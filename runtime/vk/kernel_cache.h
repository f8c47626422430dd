// KernelCache: compute pipelines built from the embedded SPIR-V at start-up.
//
// A kernel is one shader variant plus its specialization constants. Its descriptor-set layout
// and push-constant range come from reflecting the SPIR-V, and every use is checked against
// them (see check_interface). An optional VkPipelineCache file speeds up later start-ups.
#pragma once

#include <vulkan/vulkan.h>

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <string_view>

#include "embodied/core/status.h"
#include "embodied/vk/context.h"
#include "embodied/vk/spirv_reflect.h"

namespace ep::vk {

// Specialization constants with ids 0..count-1, as 32-bit patterns (int, uint or float bits).
struct SpecConstants {
  static constexpr uint32_t kMax = 12;
  uint32_t count = 0;
  uint32_t values[kMax] = {};
  SpecConstants() = default;
  SpecConstants(std::initializer_list<uint32_t> v);
  std::string key() const;
};

// The Vulkan descriptor type of a reflected binding.
VkDescriptorType descriptor_type(DescriptorKind k);

struct Kernel {
  std::string name;
  ShaderInterface iface;
  uint32_t local_size[3] = {1, 1, 1};
  VkDescriptorSetLayout set_layout = VK_NULL_HANDLE;
  VkPipelineLayout layout = VK_NULL_HANDLE;
  VkPipeline pipeline = VK_NULL_HANDLE;

  // The caller's view of the interface must equal the shader's.
  Status check_interface(uint32_t binding_count, uint32_t push_bytes) const;
};

class KernelCache {
 public:
  // `cache_file` may be empty; when it names a readable file its contents seed the cache.
  static Expected<std::unique_ptr<KernelCache>> create(Context& ctx, std::string cache_file = "");
  ~KernelCache();
  KernelCache(const KernelCache&) = delete;
  KernelCache& operator=(const KernelCache&) = delete;

  Expected<const Kernel*> get(std::string_view shader, const SpecConstants& spec = {});
  Status save() const;  // writes the pipeline cache to cache_file, if one was given
  size_t kernel_count() const { return kernels_.size(); }

 private:
  explicit KernelCache(Context& ctx) : ctx_(ctx) {}
  Context& ctx_;
  std::string cache_file_;
  VkPipelineCache cache_ = VK_NULL_HANDLE;
  std::map<std::string, std::unique_ptr<Kernel>, std::less<>> kernels_;
};

}  // namespace ep::vk
