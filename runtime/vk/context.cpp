#include "embodied/vk/context.h"

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <cstring>

#include "embodied/core/alloc_stats.h"
#include "embodied/core/log.h"
#include "embodied/vk/vk_status.h"

namespace ep::vk {

namespace {

constexpr const char* kValidationLayer = "VK_LAYER_KHRONOS_validation";

bool contains_case_insensitive(std::string_view hay, std::string_view needle) {
  if (needle.empty()) return true;
  auto it = std::search(hay.begin(), hay.end(), needle.begin(), needle.end(), [](char a, char b) {
    return std::tolower(static_cast<unsigned char>(a)) == std::tolower(static_cast<unsigned char>(b));
  });
  return it != hay.end();
}

int type_rank(VkPhysicalDeviceType t) {
  switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return 0;
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return 1;
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return 2;
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return 3;
    default: return 4;
  }
}

const char* type_name(VkPhysicalDeviceType t) {
  switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return "discrete-gpu";
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return "integrated-gpu";
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return "virtual-gpu";
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return "cpu";
    default: return "other";
  }
}

bool layer_available(const char* name) {
  uint32_t n = 0;
  if (vkEnumerateInstanceLayerProperties(&n, nullptr) != VK_SUCCESS) return false;
  std::vector<VkLayerProperties> layers(n);
  if (vkEnumerateInstanceLayerProperties(&n, layers.data()) != VK_SUCCESS) return false;
  for (const auto& l : layers) {
    if (!std::strcmp(l.layerName, name)) return true;
  }
  return false;
}

bool instance_extension_available(const char* name) {
  uint32_t n = 0;
  if (vkEnumerateInstanceExtensionProperties(nullptr, &n, nullptr) != VK_SUCCESS) return false;
  std::vector<VkExtensionProperties> exts(n);
  if (vkEnumerateInstanceExtensionProperties(nullptr, &n, exts.data()) != VK_SUCCESS) return false;
  for (const auto& e : exts) {
    if (!std::strcmp(e.extensionName, name)) return true;
  }
  return false;
}

bool device_extension_available(VkPhysicalDevice d, const char* name) {
  uint32_t n = 0;
  if (vkEnumerateDeviceExtensionProperties(d, nullptr, &n, nullptr) != VK_SUCCESS) return false;
  std::vector<VkExtensionProperties> exts(n);
  if (vkEnumerateDeviceExtensionProperties(d, nullptr, &n, exts.data()) != VK_SUCCESS) return false;
  for (const auto& e : exts) {
    if (!std::strcmp(e.extensionName, name)) return true;
  }
  return false;
}

uint64_t largest_device_local_heap(const VkPhysicalDeviceMemoryProperties& p) {
  uint64_t best = 0;
  for (uint32_t i = 0; i < p.memoryHeapCount; ++i) {
    if (p.memoryHeaps[i].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT) best = std::max(best, p.memoryHeaps[i].size);
  }
  return best;
}

}  // namespace

VKAPI_ATTR VkBool32 VKAPI_CALL debug_callback(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                              VkDebugUtilsMessageTypeFlagsEXT,
                                              const VkDebugUtilsMessengerCallbackDataEXT* data,
                                              void* user) {
  auto* ctx = static_cast<Context*>(user);
  if (severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT) {
    ctx->validation_errors_.fetch_add(1);
    EP_LOG_ERROR("vulkan validation: %s", data->pMessage);
  } else if (severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT) {
    ctx->validation_warnings_.fetch_add(1);
    EP_LOG_WARNING("vulkan validation: %s", data->pMessage);
  }
  return VK_FALSE;
}

ContextOptions options_from_environment() {
  ContextOptions o;
  if (const char* d = std::getenv("EP_VK_DEVICE")) o.device_name = d;
  if (const char* v = std::getenv("EP_VK_VALIDATION")) o.enable_validation = std::strcmp(v, "0") != 0;
  if (const char* t = std::getenv("EP_VK_FENCE_TIMEOUT_S")) {
    char* end = nullptr;
    const unsigned long long s = std::strtoull(t, &end, 10);
    if (end != t && *end == '\0' && s > 0 && s < 1000000) o.fence_timeout_ns = s * 1000ull * 1000 * 1000;
  }
  if (const char* k = std::getenv("EP_KERNEL_PROFILE")) o.kernel_profile = k;
  if (const char* p = std::getenv("EP_PROFILE_DISPATCHES")) o.profile_dispatches = *p && std::strcmp(p, "0") != 0;
  return o;
}

Expected<std::unique_ptr<Context>> Context::create(const ContextOptions& options) {
  std::unique_ptr<Context> ctx(new Context());
  ctx->options_ = options;
  EP_RETURN_IF_ERROR(ctx->init_instance());
  EP_RETURN_IF_ERROR(ctx->pick_device());
  EP_RETURN_IF_ERROR(ctx->init_device());
  ctx->profile_ = default_kernel_profile(ctx->is_cpu_device(), ctx->features_);
  if (!options.kernel_profile.empty()) {
    EP_ASSIGN_OR_RETURN(ctx->profile_, parse_kernel_profile(options.kernel_profile, ctx->profile_, ctx->features_));
  }
  EP_LOG_INFO("kernel profile: %s%s", ctx->profile_.name.c_str(), ctx->profile_.forced ? " (forced)" : "");
  return ctx;
}

Context::~Context() {
  if (device_) {
    vkDeviceWaitIdle(device_);
    vkDestroyDevice(device_, nullptr);
  }
  if (messenger_) {
    auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance_, "vkDestroyDebugUtilsMessengerEXT"));
    if (destroy) destroy(instance_, messenger_, nullptr);
  }
  if (instance_) vkDestroyInstance(instance_, nullptr);
}

Status Context::init_instance() {
  alloc::ScopeGuard driver_scope(alloc::Scope::kDriver);
  VkApplicationInfo app{};
  app.sType = VK_STRUCTURE_TYPE_APPLICATION_INFO;
  app.pApplicationName = "embodied-perceptron";
  app.pEngineName = "embodied-perceptron";
  app.apiVersion = VK_API_VERSION_1_1;

  std::vector<const char*> layers;
  std::vector<const char*> extensions;
  if (options_.enable_validation) {
    if (layer_available(kValidationLayer)) {
      layers.push_back(kValidationLayer);
      validation_ = true;
    } else {
      EP_LOG_WARNING("validation requested but %s is not installed; running without it", kValidationLayer);
    }
  }
  const bool debug_utils = validation_ && instance_extension_available(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
  if (debug_utils) extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);

  VkInstanceCreateInfo ci{};
  ci.sType = VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO;
  ci.pApplicationInfo = &app;
  ci.enabledLayerCount = static_cast<uint32_t>(layers.size());
  ci.ppEnabledLayerNames = layers.data();
  ci.enabledExtensionCount = static_cast<uint32_t>(extensions.size());
  ci.ppEnabledExtensionNames = extensions.data();
  VkResult r = vkCreateInstance(&ci, nullptr, &instance_);
  if (r != VK_SUCCESS) {
    return vk_status(r, "vkCreateInstance (is a Vulkan driver installed? Debian: mesa-vulkan-drivers)");
  }
  ++counts_.objects;

  if (debug_utils) {
    auto create = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance_, "vkCreateDebugUtilsMessengerEXT"));
    if (create) {
      VkDebugUtilsMessengerCreateInfoEXT mi{};
      mi.sType = VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT;
      mi.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT |
                           VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
      mi.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT |
                       VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                       VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
      mi.pfnUserCallback = debug_callback;
      mi.pUserData = this;
      EP_VK_RETURN_IF_ERROR(create(instance_, &mi, nullptr, &messenger_), "vkCreateDebugUtilsMessengerEXT");
      ++counts_.objects;
    }
  }
  return Status::ok();
}

Status Context::pick_device() {
  alloc::ScopeGuard driver_scope(alloc::Scope::kDriver);
  uint32_t n = 0;
  EP_VK_RETURN_IF_ERROR(vkEnumeratePhysicalDevices(instance_, &n, nullptr), "vkEnumeratePhysicalDevices");
  if (n == 0) return Status(StatusCode::kNotFound, "no Vulkan device found (install mesa-vulkan-drivers for lavapipe)");
  std::vector<VkPhysicalDevice> devs(n);
  EP_VK_RETURN_IF_ERROR(vkEnumeratePhysicalDevices(instance_, &n, devs.data()), "vkEnumeratePhysicalDevices");

  int best_rank = 1 << 30;
  std::string names;
  for (VkPhysicalDevice d : devs) {
    VkPhysicalDeviceProperties p;
    vkGetPhysicalDeviceProperties(d, &p);
    if (!names.empty()) names += ", ";
    names += p.deviceName;
    if (!contains_case_insensitive(p.deviceName, options_.device_name)) continue;
    uint32_t qn = 0;
    vkGetPhysicalDeviceQueueFamilyProperties(d, &qn, nullptr);
    std::vector<VkQueueFamilyProperties> qs(qn);
    vkGetPhysicalDeviceQueueFamilyProperties(d, &qn, qs.data());
    int family = -1;
    for (uint32_t i = 0; i < qn; ++i) {
      if (qs[i].queueFlags & VK_QUEUE_COMPUTE_BIT) {
        family = static_cast<int>(i);
        break;
      }
    }
    if (family < 0) continue;
    const int rank = type_rank(p.deviceType);
    if (rank < best_rank) {
      best_rank = rank;
      physical_ = d;
      queue_family_ = static_cast<uint32_t>(family);
      device_type_ = p.deviceType;
      device_name_ = p.deviceName;
      limits_.timestamps = qs[family].timestampValidBits > 0 && p.limits.timestampComputeAndGraphics;
    }
  }
  if (!physical_) {
    return Status::error(StatusCode::kNotFound, "no Vulkan compute device matches '%s' (found: %s)",
                         options_.device_name.c_str(), names.c_str());
  }

  VkPhysicalDeviceMaintenance3Properties m3{};
  m3.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_MAINTENANCE_3_PROPERTIES;
  VkPhysicalDeviceProperties2 p2{};
  p2.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2;
  p2.pNext = &m3;
  vkGetPhysicalDeviceProperties2(physical_, &p2);
  const VkPhysicalDeviceLimits& l = p2.properties.limits;
  limits_.max_storage_buffer_range = l.maxStorageBufferRange;
  limits_.max_allocation_bytes = m3.maxMemoryAllocationSize;
  limits_.max_buffer_bytes = m3.maxMemoryAllocationSize;  // Vulkan 1.1 has no maxBufferSize
  limits_.min_storage_offset_alignment = l.minStorageBufferOffsetAlignment;
  limits_.max_texel_buffer_elements = l.maxTexelBufferElements;
  limits_.min_texel_offset_alignment = l.minTexelBufferOffsetAlignment;
  limits_.max_shared_memory_bytes = l.maxComputeSharedMemorySize;
  limits_.max_push_constant_bytes = l.maxPushConstantsSize;
  limits_.max_workgroup_invocations = l.maxComputeWorkGroupInvocations;
  for (int i = 0; i < 3; ++i) {
    limits_.max_workgroup_size[i] = l.maxComputeWorkGroupSize[i];
    limits_.max_workgroup_count[i] = l.maxComputeWorkGroupCount[i];
  }
  limits_.max_storage_buffers_per_stage = l.maxPerStageDescriptorStorageBuffers;
  limits_.timestamp_period_ns = l.timestampPeriod;
  vkGetPhysicalDeviceMemoryProperties(physical_, &memory_props_);
  limits_.device_local_bytes = largest_device_local_heap(memory_props_);
  if (options_.max_binding_bytes_override) {
    limits_.max_storage_buffer_range = std::min<uint64_t>(limits_.max_storage_buffer_range, options_.max_binding_bytes_override);
  }
  if (options_.max_allocation_bytes_override) {
    limits_.max_allocation_bytes = std::min<uint64_t>(limits_.max_allocation_bytes, options_.max_allocation_bytes_override);
    limits_.max_buffer_bytes = limits_.max_allocation_bytes;
  }
  EP_LOG_INFO("vulkan device: %s (%s), binding <= %llu B, allocation <= %llu B", device_name_.c_str(),
              type_name(device_type_), static_cast<unsigned long long>(limits_.max_storage_buffer_range),
              static_cast<unsigned long long>(limits_.max_allocation_bytes));
  return Status::ok();
}

Status Context::init_device() {
  alloc::ScopeGuard driver_scope(alloc::Scope::kDriver);
  const float priority = 1.0f;
  VkDeviceQueueCreateInfo qi{};
  qi.sType = VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO;
  qi.queueFamilyIndex = queue_family_;
  qi.queueCount = 1;
  qi.pQueuePriorities = &priority;
  // Optional features the sparse ops need: 64-bit integers and 64-bit buffer atomics (the
  // voxel hash keys), and subgroup shuffles (shared weight loads).
  // The fp16 variants (kernel profiles) need shaderFloat16 and 16-bit storage.
  const bool ext_atomic64 = device_extension_available(physical_, VK_KHR_SHADER_ATOMIC_INT64_EXTENSION_NAME);
  const bool ext_float16 = device_extension_available(physical_, VK_KHR_SHADER_FLOAT16_INT8_EXTENSION_NAME);
  features_.cooperative_matrix = device_extension_available(physical_, "VK_KHR_cooperative_matrix");
  VkPhysicalDeviceShaderFloat16Int8Features float16{};
  float16.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_FLOAT16_INT8_FEATURES;
  VkPhysicalDevice16BitStorageFeatures storage16{};
  storage16.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_16BIT_STORAGE_FEATURES;
  storage16.pNext = ext_float16 ? &float16 : nullptr;
  VkPhysicalDeviceShaderAtomicInt64Features atomics64{};
  atomics64.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_ATOMIC_INT64_FEATURES;
  atomics64.pNext = &storage16;
  VkPhysicalDeviceFeatures2 f2{};
  f2.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2;
  f2.pNext = &atomics64;
  vkGetPhysicalDeviceFeatures2(physical_, &f2);
  features_.int64 = f2.features.shaderInt64;
  features_.float64 = f2.features.shaderFloat64;
  features_.int64_atomics = ext_atomic64 && features_.int64 && atomics64.shaderBufferInt64Atomics;
  features_.float16 = ext_float16 && float16.shaderFloat16;
  features_.storage16 = storage16.storageBuffer16BitAccess;
  VkPhysicalDeviceSubgroupProperties sub{};
  sub.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_PROPERTIES;
  VkPhysicalDeviceProperties2 p2{};
  p2.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2;
  p2.pNext = &sub;
  vkGetPhysicalDeviceProperties2(physical_, &p2);
  features_.subgroup_size = sub.subgroupSize;
  features_.subgroup_shuffle = (sub.supportedStages & VK_SHADER_STAGE_COMPUTE_BIT) &&
                               (sub.supportedOperations & VK_SUBGROUP_FEATURE_SHUFFLE_BIT);
  features_.subgroup_arithmetic = (sub.supportedStages & VK_SHADER_STAGE_COMPUTE_BIT) &&
                                  (sub.supportedOperations & VK_SUBGROUP_FEATURE_ARITHMETIC_BIT);
  VkFormatProperties fp{};
  vkGetPhysicalDeviceFormatProperties(physical_, VK_FORMAT_R32G32B32A32_SFLOAT, &fp);
  features_.texel_rgba32f = (fp.bufferFeatures & VK_FORMAT_FEATURE_UNIFORM_TEXEL_BUFFER_BIT) != 0;
  vkGetPhysicalDeviceFormatProperties(physical_, VK_FORMAT_R32G32B32A32_UINT, &fp);
  features_.texel_rgba32ui = (fp.bufferFeatures & VK_FORMAT_FEATURE_UNIFORM_TEXEL_BUFFER_BIT) != 0;

  VkPhysicalDeviceFeatures enabled{};
  enabled.shaderInt64 = features_.int64;
  limits_.shader_int64 = features_.int64;  // ops/matmul loads four floats as two 64-bit words
  enabled.shaderFloat64 = features_.float64;
  std::vector<const char*> extensions;
  const void* chain = nullptr;
  VkPhysicalDeviceShaderAtomicInt64Features enable64{};
  enable64.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_ATOMIC_INT64_FEATURES;
  enable64.shaderBufferInt64Atomics = VK_TRUE;
  if (features_.int64_atomics) {
    extensions.push_back(VK_KHR_SHADER_ATOMIC_INT64_EXTENSION_NAME);
    enable64.pNext = const_cast<void*>(chain);
    chain = &enable64;
  }
  VkPhysicalDeviceShaderFloat16Int8Features enable_f16{};
  enable_f16.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_FLOAT16_INT8_FEATURES;
  enable_f16.shaderFloat16 = VK_TRUE;
  if (features_.float16) {
    extensions.push_back(VK_KHR_SHADER_FLOAT16_INT8_EXTENSION_NAME);
    enable_f16.pNext = const_cast<void*>(chain);
    chain = &enable_f16;
  }
  VkPhysicalDevice16BitStorageFeatures enable_s16{};
  enable_s16.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_16BIT_STORAGE_FEATURES;
  enable_s16.storageBuffer16BitAccess = VK_TRUE;
  if (features_.storage16) {  // core in Vulkan 1.1
    enable_s16.pNext = const_cast<void*>(chain);
    chain = &enable_s16;
  }
  VkDeviceCreateInfo di{};
  di.sType = VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO;
  di.pNext = chain;
  di.queueCreateInfoCount = 1;
  di.pQueueCreateInfos = &qi;
  di.pEnabledFeatures = &enabled;
  di.enabledExtensionCount = static_cast<uint32_t>(extensions.size());
  di.ppEnabledExtensionNames = extensions.data();
  EP_VK_RETURN_IF_ERROR(vkCreateDevice(physical_, &di, nullptr, &device_), "vkCreateDevice");
  ++counts_.objects;
  vkGetDeviceQueue(device_, queue_family_, 0, &queue_);
  return Status::ok();
}

Status Context::check_phase(const char* what) {
  if (sealed_) {
    ++counts_.refused;
    return Status::error(StatusCode::kFailedPrecondition,
                         "Vulkan creation of '%s' requested after start-up (the plan is fixed)", what);
  }
  if (lost_) return Status(StatusCode::kDeviceLost, "the Vulkan device was lost");
  return Status::ok();
}

#define EP_DEFINE_CREATE(Type, Method, Info, Call)                          \
  Expected<Type> Context::Method(const Info& info, const char* what) {      \
    EP_RETURN_IF_ERROR(check_phase(what));                                  \
    alloc::ScopeGuard driver_scope(alloc::Scope::kDriver);                  \
    Type out = VK_NULL_HANDLE;                                              \
    VkResult r = Call;                                                      \
    if (r != VK_SUCCESS) return vk_status(r, what);                         \
    ++counts_.objects;                                                      \
    return out;                                                             \
  }

EP_DEFINE_CREATE(VkBuffer, create_buffer, VkBufferCreateInfo, vkCreateBuffer(device_, &info, nullptr, &out))
EP_DEFINE_CREATE(VkShaderModule, create_shader_module, VkShaderModuleCreateInfo,
                 vkCreateShaderModule(device_, &info, nullptr, &out))
EP_DEFINE_CREATE(VkDescriptorSetLayout, create_descriptor_set_layout, VkDescriptorSetLayoutCreateInfo,
                 vkCreateDescriptorSetLayout(device_, &info, nullptr, &out))
EP_DEFINE_CREATE(VkPipelineLayout, create_pipeline_layout, VkPipelineLayoutCreateInfo,
                 vkCreatePipelineLayout(device_, &info, nullptr, &out))
EP_DEFINE_CREATE(VkPipelineCache, create_pipeline_cache, VkPipelineCacheCreateInfo,
                 vkCreatePipelineCache(device_, &info, nullptr, &out))
EP_DEFINE_CREATE(VkDescriptorPool, create_descriptor_pool, VkDescriptorPoolCreateInfo,
                 vkCreateDescriptorPool(device_, &info, nullptr, &out))
EP_DEFINE_CREATE(VkCommandPool, create_command_pool, VkCommandPoolCreateInfo,
                 vkCreateCommandPool(device_, &info, nullptr, &out))
EP_DEFINE_CREATE(VkFence, create_fence, VkFenceCreateInfo, vkCreateFence(device_, &info, nullptr, &out))
EP_DEFINE_CREATE(VkBufferView, create_buffer_view, VkBufferViewCreateInfo,
                 vkCreateBufferView(device_, &info, nullptr, &out))
EP_DEFINE_CREATE(VkQueryPool, create_query_pool, VkQueryPoolCreateInfo,
                 vkCreateQueryPool(device_, &info, nullptr, &out))
#undef EP_DEFINE_CREATE

Expected<VkDeviceMemory> Context::allocate_memory(const VkMemoryAllocateInfo& info, const char* what) {
  EP_RETURN_IF_ERROR(check_phase(what));
  if (info.allocationSize > limits_.max_allocation_bytes) {
    return Status::error(StatusCode::kOutOfMemory, "%s: %llu bytes exceed the device's allocation limit %llu",
                         what, static_cast<unsigned long long>(info.allocationSize),
                         static_cast<unsigned long long>(limits_.max_allocation_bytes));
  }
  alloc::ScopeGuard driver_scope(alloc::Scope::kDriver);
  VkDeviceMemory out = VK_NULL_HANDLE;
  VkResult r = vkAllocateMemory(device_, &info, nullptr, &out);
  if (r != VK_SUCCESS) return vk_status(r, what);
  ++counts_.allocations;
  return out;
}

Expected<VkPipeline> Context::create_compute_pipeline(VkPipelineCache cache, const VkComputePipelineCreateInfo& info,
                                                      const char* what) {
  EP_RETURN_IF_ERROR(check_phase(what));
  alloc::ScopeGuard driver_scope(alloc::Scope::kDriver);
  VkPipeline out = VK_NULL_HANDLE;
  VkResult r = vkCreateComputePipelines(device_, cache, 1, &info, nullptr, &out);
  if (r != VK_SUCCESS) return vk_status(r, what);
  ++counts_.objects;
  return out;
}

Status Context::allocate_descriptor_sets(const VkDescriptorSetAllocateInfo& info, VkDescriptorSet* out,
                                         const char* what) {
  EP_RETURN_IF_ERROR(check_phase(what));
  alloc::ScopeGuard driver_scope(alloc::Scope::kDriver);
  EP_VK_RETURN_IF_ERROR(vkAllocateDescriptorSets(device_, &info, out), what);
  counts_.objects += info.descriptorSetCount;
  return Status::ok();
}

Status Context::allocate_command_buffers(const VkCommandBufferAllocateInfo& info, VkCommandBuffer* out,
                                         const char* what) {
  EP_RETURN_IF_ERROR(check_phase(what));
  alloc::ScopeGuard driver_scope(alloc::Scope::kDriver);
  EP_VK_RETURN_IF_ERROR(vkAllocateCommandBuffers(device_, &info, out), what);
  counts_.objects += info.commandBufferCount;
  return Status::ok();
}

Status Context::submit(VkCommandBuffer cmd, VkFence fence) {
  if (lost_) return Status(StatusCode::kDeviceLost, "the Vulkan device was lost");
  alloc::ScopeGuard driver_scope(alloc::Scope::kDriver);
  VkResult r = vkResetFences(device_, 1, &fence);
  if (r != VK_SUCCESS) return vk_status(r, "vkResetFences");
  VkSubmitInfo si{};
  si.sType = VK_STRUCTURE_TYPE_SUBMIT_INFO;
  si.commandBufferCount = 1;
  si.pCommandBuffers = &cmd;
  r = vkQueueSubmit(queue_, 1, &si, fence);
  if (r == VK_ERROR_DEVICE_LOST) lost_ = true;
  return vk_status(r, "vkQueueSubmit");
}

Status Context::wait(VkFence fence) {
  alloc::ScopeGuard driver_scope(alloc::Scope::kDriver);
  VkResult r = vkWaitForFences(device_, 1, &fence, VK_TRUE, options_.fence_timeout_ns);
  if (r == VK_ERROR_DEVICE_LOST) lost_ = true;
  if (r == VK_TIMEOUT) {
    return Status::error(StatusCode::kTimeout, "GPU work did not finish within %llu ms",
                         static_cast<unsigned long long>(options_.fence_timeout_ns / 1000000));
  }
  return vk_status(r, "vkWaitForFences");
}

Status Context::submit_and_wait(VkCommandBuffer cmd, VkFence fence) {
  EP_RETURN_IF_ERROR(submit(cmd, fence));
  return wait(fence);
}

Expected<uint32_t> Context::find_memory_type(uint32_t type_bits, bool host_visible) const {
  const VkMemoryPropertyFlags host = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
  auto find = [&](VkMemoryPropertyFlags want) -> int {
    for (uint32_t i = 0; i < memory_props_.memoryTypeCount; ++i) {
      if ((type_bits & (1u << i)) && (memory_props_.memoryTypes[i].propertyFlags & want) == want) return static_cast<int>(i);
    }
    return -1;
  };
  int t = -1;
  if (host_visible) {
    t = find(host | VK_MEMORY_PROPERTY_HOST_CACHED_BIT);
    if (t < 0) t = find(host);
  } else {
    t = find(VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
    if (t < 0) t = find(0);
  }
  if (t < 0) return Status(StatusCode::kUnsupported, "no suitable Vulkan memory type");
  return static_cast<uint32_t>(t);
}

Expected<std::vector<DeviceDescription>> list_devices() {
  alloc::ScopeGuard driver_scope(alloc::Scope::kDriver);
  VkApplicationInfo app{};
  app.sType = VK_STRUCTURE_TYPE_APPLICATION_INFO;
  app.apiVersion = VK_API_VERSION_1_1;
  VkInstanceCreateInfo ci{};
  ci.sType = VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO;
  ci.pApplicationInfo = &app;
  VkInstance inst = VK_NULL_HANDLE;
  EP_VK_RETURN_IF_ERROR(vkCreateInstance(&ci, nullptr, &inst), "vkCreateInstance");
  uint32_t n = 0;
  vkEnumeratePhysicalDevices(inst, &n, nullptr);
  std::vector<VkPhysicalDevice> devs(n);
  vkEnumeratePhysicalDevices(inst, &n, devs.data());
  std::vector<DeviceDescription> out;
  for (VkPhysicalDevice d : devs) {
    VkPhysicalDeviceProperties p;
    vkGetPhysicalDeviceProperties(d, &p);
    VkPhysicalDeviceMemoryProperties mp;
    vkGetPhysicalDeviceMemoryProperties(d, &mp);
    out.push_back({p.deviceName, type_name(p.deviceType), p.apiVersion, largest_device_local_heap(mp)});
  }
  vkDestroyInstance(inst, nullptr);
  return out;
}

}  // namespace ep::vk
