#include "embodied/vk/kernel_cache.h"

#include <cstdio>
#include <vector>

#include "embodied/core/alloc_stats.h"
#include "embodied/core/log.h"
#include "embodied/vk/shader_blob.h"
#include "embodied/vk/vk_status.h"

namespace ep::vk {

VkDescriptorType descriptor_type(DescriptorKind k) {
  switch (k) {
    case DescriptorKind::kUniformBuffer: return VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER;
    case DescriptorKind::kUniformTexelBuffer:
    case DescriptorKind::kUniformTexelBufferUint: return VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER;
    case DescriptorKind::kStorageTexelBuffer: return VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER;
    default: return VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
  }
}

SpecConstants::SpecConstants(std::initializer_list<uint32_t> v) {
  for (uint32_t x : v) {
    if (count < kMax) values[count++] = x;
  }
}

std::string SpecConstants::key() const {
  std::string k;
  for (uint32_t i = 0; i < count; ++i) {
    k += '|';
    k += std::to_string(values[i]);
  }
  return k;
}

Status Kernel::check_interface(uint32_t binding_count, uint32_t push_bytes) const {
  if (binding_count != iface.binding_count) {
    return Status::error(StatusCode::kInvalidArgument, "kernel '%s' declares %u bindings, the call gives %u",
                         name.c_str(), iface.binding_count, binding_count);
  }
  if (push_bytes != iface.push_constant_bytes) {
    return Status::error(StatusCode::kInvalidArgument,
                         "kernel '%s' has a %u-byte push-constant block, the call gives %u bytes", name.c_str(),
                         iface.push_constant_bytes, push_bytes);
  }
  return Status::ok();
}

Expected<std::unique_ptr<KernelCache>> KernelCache::create(Context& ctx, std::string cache_file) {
  std::unique_ptr<KernelCache> kc(new KernelCache(ctx));
  kc->cache_file_ = std::move(cache_file);
  std::vector<char> seed;
  if (!kc->cache_file_.empty()) {
    if (FILE* f = std::fopen(kc->cache_file_.c_str(), "rb")) {
      std::fseek(f, 0, SEEK_END);
      long n = std::ftell(f);
      std::fseek(f, 0, SEEK_SET);
      if (n > 0) {
        seed.resize(static_cast<size_t>(n));
        if (std::fread(seed.data(), 1, seed.size(), f) != seed.size()) seed.clear();
      }
      std::fclose(f);
    }
  }
  VkPipelineCacheCreateInfo ci{};
  ci.sType = VK_STRUCTURE_TYPE_PIPELINE_CACHE_CREATE_INFO;
  ci.initialDataSize = seed.size();
  ci.pInitialData = seed.empty() ? nullptr : seed.data();
  auto cache = ctx.create_pipeline_cache(ci, "pipeline cache");
  if (!cache && !seed.empty()) {  // a stale or foreign cache file: start empty
    ci.initialDataSize = 0;
    ci.pInitialData = nullptr;
    cache = ctx.create_pipeline_cache(ci, "pipeline cache");
  }
  if (!cache) return cache.status();
  kc->cache_ = *cache;
  return kc;
}

KernelCache::~KernelCache() {
  VkDevice d = ctx_.device();
  for (auto& [key, k] : kernels_) {
    vkDestroyPipeline(d, k->pipeline, nullptr);
    vkDestroyPipelineLayout(d, k->layout, nullptr);
    vkDestroyDescriptorSetLayout(d, k->set_layout, nullptr);
  }
  if (cache_) vkDestroyPipelineCache(d, cache_, nullptr);
}

Expected<const Kernel*> KernelCache::get(std::string_view shader, const SpecConstants& spec) {
  std::string key(shader);
  key += spec.key();
  if (auto it = kernels_.find(key); it != kernels_.end()) return static_cast<const Kernel*>(it->second.get());

  const ShaderBlob* blob = find_shader(shader);
  if (!blob) return Status::error(StatusCode::kNotFound, "no shader variant '%.*s' in this build",
                                  static_cast<int>(shader.size()), shader.data());
  auto iface = reflect_spirv({blob->words, blob->word_count});
  if (!iface) return iface.status().with_context("shader '%s'", blob->name);
  if (iface->push_constant_bytes > ctx_.limits().max_push_constant_bytes) {
    return Status::error(StatusCode::kUnsupported, "shader '%s' pushes %u bytes, the device allows %u", blob->name,
                         iface->push_constant_bytes, ctx_.limits().max_push_constant_bytes);
  }
  for (uint32_t i = 0; i < spec.count; ++i) {
    bool declared = false;
    for (uint32_t j = 0; j < iface->spec_constant_count; ++j) declared |= iface->spec_constant_ids[j] == i;
    if (!declared) {
      return Status::error(StatusCode::kInvalidArgument, "shader '%s' has no specialization constant %u", blob->name, i);
    }
  }

  auto k = std::make_unique<Kernel>();
  k->name = key;
  k->iface = *iface;
  for (int i = 0; i < 3; ++i) k->local_size[i] = iface->local_size[i];

  VkDescriptorSetLayoutBinding bindings[ShaderInterface::kMaxBindings];
  for (uint32_t b = 0; b < iface->binding_count; ++b) {
    bindings[b] = {};
    bindings[b].binding = b;
    bindings[b].descriptorType = descriptor_type(iface->bindings[b]);
    bindings[b].descriptorCount = 1;
    bindings[b].stageFlags = VK_SHADER_STAGE_COMPUTE_BIT;
  }
  VkDescriptorSetLayoutCreateInfo sli{};
  sli.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO;
  sli.bindingCount = iface->binding_count;
  sli.pBindings = bindings;
  EP_ASSIGN_OR_RETURN(k->set_layout, ctx_.create_descriptor_set_layout(sli, blob->name));

  VkPushConstantRange pcr{VK_SHADER_STAGE_COMPUTE_BIT, 0, iface->push_constant_bytes};
  VkPipelineLayoutCreateInfo pli{};
  pli.sType = VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO;
  pli.setLayoutCount = 1;
  pli.pSetLayouts = &k->set_layout;
  pli.pushConstantRangeCount = iface->push_constant_bytes ? 1 : 0;
  pli.pPushConstantRanges = &pcr;
  auto layout = ctx_.create_pipeline_layout(pli, blob->name);
  if (!layout) {
    vkDestroyDescriptorSetLayout(ctx_.device(), k->set_layout, nullptr);
    return layout.status();
  }
  k->layout = *layout;

  VkShaderModuleCreateInfo smi{};
  smi.sType = VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO;
  smi.codeSize = blob->word_count * sizeof(uint32_t);
  smi.pCode = blob->words;
  auto module = ctx_.create_shader_module(smi, blob->name);
  if (!module) {
    vkDestroyPipelineLayout(ctx_.device(), k->layout, nullptr);
    vkDestroyDescriptorSetLayout(ctx_.device(), k->set_layout, nullptr);
    return module.status();
  }

  VkSpecializationMapEntry entries[SpecConstants::kMax];
  for (uint32_t i = 0; i < spec.count; ++i) entries[i] = {i, i * 4u, 4u};
  VkSpecializationInfo si{spec.count, entries, spec.count * 4u, spec.values};
  VkComputePipelineCreateInfo pci{};
  pci.sType = VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO;
  pci.stage.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO;
  pci.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
  pci.stage.module = *module;
  pci.stage.pName = "main";
  pci.stage.pSpecializationInfo = spec.count ? &si : nullptr;
  pci.layout = k->layout;
  auto pipeline = ctx_.create_compute_pipeline(cache_, pci, blob->name);
  vkDestroyShaderModule(ctx_.device(), *module, nullptr);
  if (!pipeline) {
    vkDestroyPipelineLayout(ctx_.device(), k->layout, nullptr);
    vkDestroyDescriptorSetLayout(ctx_.device(), k->set_layout, nullptr);
    return pipeline.status();
  }
  k->pipeline = *pipeline;
  const Kernel* out = k.get();
  kernels_.emplace(std::move(key), std::move(k));
  return out;
}

Status KernelCache::save() const {
  if (cache_file_.empty()) return Status::ok();
  alloc::ScopeGuard driver_scope(alloc::Scope::kDriver);
  size_t n = 0;
  EP_VK_RETURN_IF_ERROR(vkGetPipelineCacheData(ctx_.device(), cache_, &n, nullptr), "vkGetPipelineCacheData");
  std::vector<char> data(n);
  EP_VK_RETURN_IF_ERROR(vkGetPipelineCacheData(ctx_.device(), cache_, &n, data.data()), "vkGetPipelineCacheData");
  std::string tmp = cache_file_ + ".tmp";
  FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) return Status::error(StatusCode::kIoError, "cannot write pipeline cache '%s'", tmp.c_str());
  const bool ok = std::fwrite(data.data(), 1, n, f) == n;
  std::fclose(f);
  if (!ok || std::rename(tmp.c_str(), cache_file_.c_str()) != 0) {
    return Status::error(StatusCode::kIoError, "cannot write pipeline cache '%s'", cache_file_.c_str());
  }
  return Status::ok();
}

}  // namespace ep::vk
