// Descriptor creation for a graph: every binding checked against the device's limits, one
// descriptor set per dispatch, texel-buffer views shared by bindings of the same range.
#include <map>
#include <tuple>
#include <vector>

#include "embodied/core/alloc_stats.h"
#include "embodied/vk/graph.h"
#include "embodied/vk/graph_limits.h"
#include "embodied/vk/vk_status.h"

namespace ep::vk {

Status GraphBuilder::check_binding(const Command& c, uint32_t b, uint64_t* range_out) const {
  const DeviceLimits& lim = ctx_.limits();
  const Arg& a = args_[c.first_arg + b];
  const TensorInfo& ti = tensors_[a.tensor];
  const uint64_t range = a.range == kWholeTensor ? ti.bytes - a.offset : a.range;
  const DescriptorKind kind = c.kernel->iface.bindings[b];
  if (is_texel(kind)) {
    // 16-byte texels: offset and range in whole texels, within the device's view limit.
    const uint64_t offset = ti.offset + a.offset;
    const uint64_t texels = range / 16;
    if (offset % texel_alignment(lim) || range % 16 || texels == 0 || texels > lim.max_texel_buffer_elements) {
      return Status::error(StatusCode::kInvalidArgument,
                           "kernel '%s' binding %u: texel view of '%s' at offset %llu, %llu texels (alignment %llu, "
                           "at most %llu texels)",
                           c.kernel->name.c_str(), b, ti.name.c_str(), static_cast<unsigned long long>(a.offset),
                           static_cast<unsigned long long>(texels), static_cast<unsigned long long>(texel_alignment(lim)),
                           static_cast<unsigned long long>(lim.max_texel_buffer_elements));
    }
    *range_out = 0;
    return Status::ok();
  }
  const bool uniform = kind == DescriptorKind::kUniformBuffer;
  if (!uniform && range > lim.max_storage_buffer_range) {
    return Status::error(StatusCode::kUnsupported,
                         "kernel '%s' binding %u: %llu bytes of '%s' exceed maxStorageBufferRange (%llu); the op must split it",
                         c.kernel->name.c_str(), b, static_cast<unsigned long long>(range), ti.name.c_str(),
                         static_cast<unsigned long long>(lim.max_storage_buffer_range));
  }
  const uint64_t offset = ti.offset + a.offset;
  if (offset % lim.min_storage_offset_alignment) {
    return Status::error(StatusCode::kInvalidArgument,
                         "kernel '%s' binding %u: offset %llu into '%s' is not %llu-byte aligned",
                         c.kernel->name.c_str(), b, static_cast<unsigned long long>(a.offset), ti.name.c_str(),
                         static_cast<unsigned long long>(lim.min_storage_offset_alignment));
  }
  *range_out = uniform ? 0 : range;
  return Status::ok();
}

Status GraphBuilder::create_descriptor_sets(Graph& graph, std::vector<VkDescriptorSet>* sets_out) {
  VkDevice dev = ctx_.device();
  Footprint& fp = graph.footprint_;
  uint32_t n_storage = 0, n_uniform = 0, n_texel = 0, n_storage_texel = 0, n_sets = 0;
  for (const Command& c : commands_) {
    if (c.kind != Kind::kDispatch && c.kind != Kind::kDispatchIndirect) continue;
    ++n_sets;
    for (uint32_t b = 0; b < c.arg_count; ++b) {
      const DescriptorKind k = c.kernel->iface.bindings[b];
      (k == DescriptorKind::kUniformBuffer        ? n_uniform
       : k == DescriptorKind::kStorageTexelBuffer ? n_storage_texel
       : is_texel(k)                              ? n_texel
                                                  : n_storage) += 1;
    }
  }
  std::vector<VkDescriptorSet>& sets = *sets_out;  // by command index; dispatches only
  sets.assign(commands_.size(), VK_NULL_HANDLE);
  if (n_sets) {
    VkDescriptorPoolSize sizes[4];
    uint32_t ns = 0;
    if (n_storage) sizes[ns++] = {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, n_storage};
    if (n_uniform) sizes[ns++] = {VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, n_uniform};
    if (n_texel) sizes[ns++] = {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, n_texel};
    if (n_storage_texel) sizes[ns++] = {VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER, n_storage_texel};
    VkDescriptorPoolCreateInfo dpi{};
    dpi.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO;
    dpi.maxSets = n_sets;
    dpi.poolSizeCount = ns;
    dpi.pPoolSizes = sizes;
    EP_ASSIGN_OR_RETURN(graph.descriptor_pool_, ctx_.create_descriptor_pool(dpi, "descriptor pool"));
    std::vector<VkDescriptorBufferInfo> infos;
    std::vector<VkBufferView> texels;
    std::vector<VkWriteDescriptorSet> writes;
    // Texel-buffer views, one per distinct (block, offset, range, format).
    std::map<std::tuple<uint32_t, uint64_t, uint64_t, bool>, VkBufferView> views;
    for (size_t i = 0; i < commands_.size(); ++i) {
      const Command& c = commands_[i];
      if (c.kind != Kind::kDispatch && c.kind != Kind::kDispatchIndirect) continue;
      VkDescriptorSetAllocateInfo sai{};
      sai.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO;
      sai.descriptorPool = graph.descriptor_pool_;
      sai.descriptorSetCount = 1;
      sai.pSetLayouts = &c.kernel->set_layout;
      EP_RETURN_IF_ERROR(ctx_.allocate_descriptor_sets(sai, &sets[i], "descriptor set"));
      infos.clear();
      texels.clear();
      writes.clear();
      infos.reserve(c.arg_count);
      texels.reserve(c.arg_count);
      for (uint32_t b = 0; b < c.arg_count; ++b) {
        const Arg& a = args_[c.first_arg + b];
        const TensorInfo& ti = tensors_[a.tensor];
        const uint64_t range = a.range == kWholeTensor ? ti.bytes - a.offset : a.range;
        const DescriptorKind kind = c.kernel->iface.bindings[b];
        uint64_t checked = 0;
        EP_RETURN_IF_ERROR(check_binding(c, b, &checked));
        VkWriteDescriptorSet w{};
        w.sType = VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET;
        w.dstSet = sets[i];
        w.dstBinding = b;
        w.descriptorCount = 1;
        w.descriptorType = descriptor_type(kind);
        if (is_texel(kind)) {
          // 16-byte texels: offset and range in whole texels (check_binding held them to the limits).
          const uint64_t offset = ti.offset + a.offset;
          const uint64_t texels_in_range = range / 16;
          const bool uint_texels = kind == DescriptorKind::kUniformTexelBufferUint;
          const auto key = std::make_tuple(ti.block, offset, texels_in_range * 16, uint_texels);
          auto it = views.find(key);
          if (it == views.end()) {
            VkBufferViewCreateInfo vi{};
            vi.sType = VK_STRUCTURE_TYPE_BUFFER_VIEW_CREATE_INFO;
            vi.buffer = graph.blocks_[ti.block].buffer;
            vi.format = uint_texels ? VK_FORMAT_R32G32B32A32_UINT : VK_FORMAT_R32G32B32A32_SFLOAT;
            vi.offset = offset;
            vi.range = texels_in_range * 16;
            EP_ASSIGN_OR_RETURN(VkBufferView view, ctx_.create_buffer_view(vi, "texel buffer view"));
            graph.buffer_views_.push_back(view);
            it = views.emplace(key, view).first;
          }
          texels.push_back(it->second);
          w.pTexelBufferView = &texels.back();
          writes.push_back(w);
          continue;
        }
        const uint64_t offset = ti.offset + a.offset;
        infos.push_back({graph.blocks_[ti.block].buffer, offset, range});
        w.pBufferInfo = &infos.back();
        writes.push_back(w);
      }
      alloc::ScopeGuard driver_scope(alloc::Scope::kDriver);
      vkUpdateDescriptorSets(dev, static_cast<uint32_t>(writes.size()), writes.data(), 0, nullptr);
    }
  }
  fp.descriptor_sets = n_sets;
  fp.texel_views = static_cast<uint32_t>(graph.buffer_views_.size());
  return Status::ok();
}

}  // namespace ep::vk
