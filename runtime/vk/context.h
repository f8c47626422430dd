// Context: the Vulkan instance, the chosen device, its compute queue and its limits.
//
// Device choice prefers a real GPU (discrete, then integrated, virtual, CPU); a name option or
// EP_VK_DEVICE forces one (tests force lavapipe, "llvmpipe"). Validation layers are enabled on
// request when installed, and every message they print is counted.
//
// Every Vulkan object and memory the runtime creates goes through this class, so it can count
// them and refuse them after seal(): after start-up, a creation request is an error.
// Thread-safety: one thread at a time (the inference thread).
#pragma once

#include <vulkan/vulkan.h>

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/vk/kernel_profile.h"

namespace ep::vk {

struct ContextOptions {
  std::string device_name;        // substring of the device name, case-insensitive; "" = best
  bool enable_validation = false; // use VK_LAYER_KHRONOS_validation when installed
  uint64_t fence_timeout_ns = 300ull * 1000 * 1000 * 1000;  // every wait becomes kTimeout past this
  // For tests: pretend the device has smaller limits, to exercise splitting on a small model.
  uint64_t max_binding_bytes_override = 0;
  uint64_t max_allocation_bytes_override = 0;
  std::string kernel_profile;  // EP_KERNEL_PROFILE syntax (vk/kernel_profile.h); "" = the device's choice
  // Every dispatch of a graph built here is timed on its own; Graph::profile_report() sums them.
  bool profile_dispatches = false;
};

// Options from the environment: EP_VK_DEVICE (name), EP_VK_VALIDATION=1, EP_VK_FENCE_TIMEOUT_S
// (seconds a submission may run; default 300: a full-size occupancy answer on a CPU driver
// takes longer), EP_KERNEL_PROFILE (the shader variants, vk/kernel_profile.h),
// EP_PROFILE_DISPATCHES=1 (profile_dispatches).
ContextOptions options_from_environment();

struct DeviceLimits {
  uint64_t max_storage_buffer_range = 0;  // bytes one storage binding may span
  uint64_t max_allocation_bytes = 0;      // one VkDeviceMemory
  uint64_t max_buffer_bytes = 0;
  uint64_t min_storage_offset_alignment = 0;
  uint64_t max_texel_buffer_elements = 0;    // texels one texel-buffer view may span
  uint64_t min_texel_offset_alignment = 0;
  uint32_t max_shared_memory_bytes = 0;
  uint32_t max_push_constant_bytes = 0;
  uint32_t max_workgroup_invocations = 0;
  uint32_t max_workgroup_size[3] = {};
  uint32_t max_workgroup_count[3] = {};
  uint32_t max_storage_buffers_per_stage = 0;
  float timestamp_period_ns = 0;
  bool timestamps = false;
  uint64_t device_local_bytes = 0;  // size of the largest device-local heap
  bool shader_int64 = false;        // 64-bit integers in shaders (enabled when supported)
};

struct DeviceFeatures {
  bool int64 = false;
  bool int64_atomics = false;     // required by the voxel hash
  bool float64 = false;           // exact voxel division
  bool subgroup_shuffle = false;  // required by the shared-weight conv shaders
  uint32_t subgroup_size = 0;
  bool texel_rgba32f = false;     // uniform texel buffers of R32G32B32A32_SFLOAT (ops/conv2d)
  bool texel_rgba32ui = false;    // and of R32G32B32A32_UINT (packed halves, ops/winograd3d)
  bool subgroup_arithmetic = false;  // subgroupAdd / subgroupMax in compute shaders
  bool float16 = false;              // shaderFloat16 (enabled when supported)
  bool storage16 = false;            // 16-bit storage-buffer access (enabled when supported)
  bool cooperative_matrix = false;   // VK_KHR_cooperative_matrix is offered
};

struct CreationCounts {
  uint64_t objects = 0;      // vkCreate* and vkAllocate{CommandBuffers,DescriptorSets}
  uint64_t allocations = 0;  // vkAllocateMemory
  uint64_t refused = 0;      // requests refused after seal()
};

class Context {
 public:
  static Expected<std::unique_ptr<Context>> create(const ContextOptions& options);
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;

  VkInstance instance() const { return instance_; }
  VkPhysicalDevice physical_device() const { return physical_; }
  VkDevice device() const { return device_; }
  VkQueue queue() const { return queue_; }
  uint32_t queue_family() const { return queue_family_; }
  const DeviceLimits& limits() const { return limits_; }
  const DeviceFeatures& features() const { return features_; }
  // The shader variants the ops use here (vk/kernel_profile.h): chosen from the device, or
  // forced by EP_KERNEL_PROFILE / ContextOptions::kernel_profile.
  const KernelProfile& profile() const { return profile_; }
  const std::string& device_name() const { return device_name_; }
  bool is_cpu_device() const { return device_type_ == VK_PHYSICAL_DEVICE_TYPE_CPU; }
  const ContextOptions& options() const { return options_; }
  const VkPhysicalDeviceMemoryProperties& memory_properties() const { return memory_props_; }

  // Validation messages seen so far (errors and warnings), when validation is on.
  bool validation_enabled() const { return validation_; }
  uint64_t validation_errors() const { return validation_errors_.load(); }
  uint64_t validation_warnings() const { return validation_warnings_.load(); }

  // Ends the start-up phase: later create/allocate calls fail with kFailedPrecondition.
  void seal() { sealed_ = true; }
  void unseal_for_teardown() { sealed_ = false; }
  bool sealed() const { return sealed_; }
  CreationCounts creation_counts() const { return counts_; }

  // Counted, phase-checked creation. Each returns the object or a Status naming `what`.
  Expected<VkBuffer> create_buffer(const VkBufferCreateInfo& info, const char* what);
  Expected<VkDeviceMemory> allocate_memory(const VkMemoryAllocateInfo& info, const char* what);
  Expected<VkShaderModule> create_shader_module(const VkShaderModuleCreateInfo& info, const char* what);
  Expected<VkDescriptorSetLayout> create_descriptor_set_layout(const VkDescriptorSetLayoutCreateInfo& info, const char* what);
  Expected<VkPipelineLayout> create_pipeline_layout(const VkPipelineLayoutCreateInfo& info, const char* what);
  Expected<VkPipeline> create_compute_pipeline(VkPipelineCache cache, const VkComputePipelineCreateInfo& info, const char* what);
  Expected<VkPipelineCache> create_pipeline_cache(const VkPipelineCacheCreateInfo& info, const char* what);
  Expected<VkDescriptorPool> create_descriptor_pool(const VkDescriptorPoolCreateInfo& info, const char* what);
  Status allocate_descriptor_sets(const VkDescriptorSetAllocateInfo& info, VkDescriptorSet* out, const char* what);
  Expected<VkCommandPool> create_command_pool(const VkCommandPoolCreateInfo& info, const char* what);
  Status allocate_command_buffers(const VkCommandBufferAllocateInfo& info, VkCommandBuffer* out, const char* what);
  Expected<VkFence> create_fence(const VkFenceCreateInfo& info, const char* what);
  Expected<VkQueryPool> create_query_pool(const VkQueryPoolCreateInfo& info, const char* what);
  Expected<VkBufferView> create_buffer_view(const VkBufferViewCreateInfo& info, const char* what);

  // Submits one command buffer and waits for `fence` (reset first) up to the fence timeout.
  // Driver allocations inside are attributed to the driver scope.
  Status submit_and_wait(VkCommandBuffer cmd, VkFence fence);
  Status submit(VkCommandBuffer cmd, VkFence fence);
  Status wait(VkFence fence);

  // Memory type for a category: device-local first, host-visible when `host_visible`.
  Expected<uint32_t> find_memory_type(uint32_t type_bits, bool host_visible) const;

 private:
  Context() = default;
  Status check_phase(const char* what);
  Status init_instance();
  Status pick_device();
  Status init_device();

  ContextOptions options_;
  VkInstance instance_ = VK_NULL_HANDLE;
  VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
  VkPhysicalDevice physical_ = VK_NULL_HANDLE;
  VkDevice device_ = VK_NULL_HANDLE;
  VkQueue queue_ = VK_NULL_HANDLE;
  uint32_t queue_family_ = 0;
  VkPhysicalDeviceType device_type_ = VK_PHYSICAL_DEVICE_TYPE_OTHER;
  VkPhysicalDeviceMemoryProperties memory_props_{};
  DeviceLimits limits_;
  DeviceFeatures features_;
  KernelProfile profile_;
  std::string device_name_;
  bool validation_ = false;
  bool sealed_ = false;
  bool lost_ = false;
  CreationCounts counts_;
  std::atomic<uint64_t> validation_errors_{0};
  std::atomic<uint64_t> validation_warnings_{0};

  friend VKAPI_ATTR VkBool32 VKAPI_CALL debug_callback(VkDebugUtilsMessageSeverityFlagBitsEXT,
                                                       VkDebugUtilsMessageTypeFlagsEXT,
                                                       const VkDebugUtilsMessengerCallbackDataEXT*,
                                                       void*);
};

// Names and kinds of the Vulkan devices present (for `embodied devices`).
struct DeviceDescription {
  std::string name;
  std::string type;
  uint32_t api_version = 0;
  uint64_t device_local_bytes = 0;
};
Expected<std::vector<DeviceDescription>> list_devices();

}  // namespace ep::vk
