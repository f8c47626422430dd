#include "embodied/vk/graph.h"

#include <algorithm>
#include <map>
#include <tuple>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <cstring>

#include "embodied/core/alloc_stats.h"
#include "embodied/core/log.h"
#include "embodied/plan/lifetime_planner.h"
#include "embodied/vk/vk_status.h"

namespace ep::vk {

namespace {

constexpr uint64_t kTensorAlignment = 256;      // >= minStorageBufferOffsetAlignment everywhere
constexpr uint64_t kUploadWindowBytes = 8ull << 20;

uint64_t align_up(uint64_t v, uint64_t a) { return (v + a - 1) / a * a; }

uint64_t texel_alignment(const DeviceLimits& l) { return std::max<uint64_t>(l.min_texel_offset_alignment, 16); }

struct Range {
  uint32_t block;
  uint64_t begin, end;
  bool overlaps(const Range& o) const { return block == o.block && begin < o.end && o.begin < end; }
};

bool is_host_visible_category(MemoryCategory c) { return c == MemoryCategory::kStaging; }

}  // namespace

const char* category_name(MemoryCategory c) {
  switch (c) {
    case MemoryCategory::kWeights: return "weights";
    case MemoryCategory::kActivations: return "activations";
    case MemoryCategory::kState: return "state";
    case MemoryCategory::kStaging: return "staging";
    default: return "?";
  }
}

GraphBuilder::GraphBuilder(Context& ctx, KernelCache& kernels) : ctx_(ctx), kernels_(kernels) {
  segments_.push_back("main");
  const char* p = std::getenv("EP_PROFILE_DISPATCHES");
  profile_ = p && *p && std::strcmp(p, "0") != 0;
}

TensorId GraphBuilder::tensor(std::string_view name, uint64_t bytes, MemoryCategory category, const void* init) {
  TensorInfo t;
  t.name = std::string(name);
  t.bytes = bytes;
  t.category = category;
  t.init = init;
  tensors_.push_back(std::move(t));
  return static_cast<TensorId>(tensors_.size() - 1);
}

TensorId GraphBuilder::tensor(std::string_view name, uint64_t bytes, MemoryCategory category, InitProducer produce) {
  const TensorId id = tensor(name, bytes, category, nullptr);
  tensors_[id].produce = std::move(produce);
  return id;
}

uint32_t GraphBuilder::begin_segment(std::string_view name) {
  segments_.push_back(std::string(name));
  current_segment_ = static_cast<uint32_t>(segments_.size() - 1);
  current_stage_ = -1;
  return current_segment_;
}

void GraphBuilder::begin_stage(std::string_view name) {
  parent_stage_ = std::string(name);
  stages_.push_back({std::string(name), current_segment_});
  current_stage_ = static_cast<int>(stages_.size() - 1);
}

Status GraphBuilder::check_tensor(TensorId t, uint64_t offset, uint64_t bytes, const char* what) const {
  if (t >= tensors_.size()) return Status::error(StatusCode::kInvalidArgument, "%s: unknown tensor id %u", what, t);
  const TensorInfo& ti = tensors_[t];
  if (offset > ti.bytes || bytes > ti.bytes - offset) {
    return Status::error(StatusCode::kOutOfRange, "%s: range [%llu, +%llu) outside tensor '%s' (%llu bytes)", what,
                         static_cast<unsigned long long>(offset), static_cast<unsigned long long>(bytes),
                         ti.name.c_str(), static_cast<unsigned long long>(ti.bytes));
  }
  return Status::ok();
}

Status GraphBuilder::add_dispatch(Kind kind, std::string_view shader, const SpecConstants& spec,
                                  std::span<const Arg> args, const void* push, uint32_t push_bytes, Groups groups,
                                  TensorId counts, uint64_t counts_offset) {
  if (built_) return Status(StatusCode::kFailedPrecondition, "graph already built");
  EP_ASSIGN_OR_RETURN(const Kernel* k, kernels_.get(shader, spec));
  EP_RETURN_IF_ERROR(k->check_interface(static_cast<uint32_t>(args.size()), push_bytes));
  for (const Arg& a : args) {
    if (a.tensor >= tensors_.size()) {
      return Status::error(StatusCode::kInvalidArgument, "kernel '%s': unknown tensor id", k->name.c_str());
    }
    const uint64_t range = a.range == kWholeTensor ? tensors_[a.tensor].bytes - std::min(a.offset, tensors_[a.tensor].bytes) : a.range;
    EP_RETURN_IF_ERROR(check_tensor(a.tensor, a.offset, range, k->name.c_str()));
    if (range == 0) {
      return Status::error(StatusCode::kInvalidArgument, "kernel '%s': empty binding of '%s'", k->name.c_str(),
                           tensors_[a.tensor].name.c_str());
    }
  }
  // Texel-buffer bindings (the shader's reflection says which) are read-only views of 16-byte
  // texels (vec4 or uvec4): whole texels, within maxTexelBufferElements, at an aligned offset
  // (tensors are placed at texel-aligned offsets, so the view's offset into its tensor decides).
  for (uint32_t b = 0; b < args.size(); ++b) {
    const DescriptorKind kind = k->iface.bindings[b];
    if (!is_texel(kind)) continue;
    const Arg& a = args[b];
    const TensorInfo& ti = tensors_[a.tensor];
    const uint64_t range = a.range == kWholeTensor ? ti.bytes - a.offset : a.range;
    const DeviceLimits& l = ctx_.limits();
    // RGBA32F storage texel buffers are required of every Vulkan device (as RGBA32F storage images).
    const bool storage = kind == DescriptorKind::kStorageTexelBuffer;
    if (!storage && (kind == DescriptorKind::kUniformTexelBuffer ? !ctx_.features().texel_rgba32f : !ctx_.features().texel_rgba32ui)) {
      return Status::error(StatusCode::kUnsupported, "kernel '%s': the device has no %s uniform texel buffers",
                           k->name.c_str(), kind == DescriptorKind::kUniformTexelBuffer ? "RGBA32F" : "RGBA32UI");
    }
    if (!storage && a.access != Access::kRead) {
      return Status::error(StatusCode::kInvalidArgument, "kernel '%s' binding %u: a texel buffer is read-only",
                           k->name.c_str(), b);
    }
    if (a.offset % texel_alignment(l) || range % 16 || range / 16 > l.max_texel_buffer_elements) {
      return Status::error(StatusCode::kInvalidArgument,
                           "kernel '%s' binding %u: texel view of '%s' at offset %llu, %llu bytes (alignment %llu, "
                           "at most %llu 16-byte texels)",
                           k->name.c_str(), b, ti.name.c_str(), static_cast<unsigned long long>(a.offset),
                           static_cast<unsigned long long>(range), static_cast<unsigned long long>(texel_alignment(l)),
                           static_cast<unsigned long long>(l.max_texel_buffer_elements));
    }
  }
  if (kind == Kind::kDispatch) {
    const DeviceLimits& l = ctx_.limits();
    if (groups.x == 0 || groups.y == 0 || groups.z == 0) {
      return Status::error(StatusCode::kInvalidArgument, "kernel '%s': zero workgroups", k->name.c_str());
    }
    if (groups.x > l.max_workgroup_count[0] || groups.y > l.max_workgroup_count[1] || groups.z > l.max_workgroup_count[2]) {
      return Status::error(StatusCode::kUnsupported, "kernel '%s': %u x %u x %u workgroups exceed the device limit",
                           k->name.c_str(), groups.x, groups.y, groups.z);
    }
  } else {
    EP_RETURN_IF_ERROR(check_tensor(counts, counts_offset, 12, "indirect dispatch counts"));
    if (counts_offset % 4) return Status(StatusCode::kInvalidArgument, "indirect counts must be 4-byte aligned");
  }
  if (profile_) {
    stages_.push_back({(parent_stage_.empty() ? std::string("-") : parent_stage_) + "/" + k->name, current_segment_});
    current_stage_ = static_cast<int>(stages_.size() - 1);
  }
  Command c;
  c.kind = kind;
  c.segment = current_segment_;
  c.stage = current_stage_;
  c.kernel = k;
  c.first_arg = static_cast<uint32_t>(args_.size());
  c.arg_count = static_cast<uint32_t>(args.size());
  args_.insert(args_.end(), args.begin(), args.end());
  c.push_offset = static_cast<uint32_t>(push_data_.size());
  c.push_bytes = push_bytes;
  if (push_bytes) {
    const auto* p = static_cast<const uint8_t*>(push);
    push_data_.insert(push_data_.end(), p, p + push_bytes);
  }
  c.groups = groups;
  c.aux = counts;
  c.aux_offset = counts_offset;
  commands_.push_back(c);
  return Status::ok();
}

Status GraphBuilder::dispatch(std::string_view shader, const SpecConstants& spec, std::span<const Arg> args,
                              const void* push, uint32_t push_bytes, Groups groups) {
  return add_dispatch(Kind::kDispatch, shader, spec, args, push, push_bytes, groups, kNoTensor, 0);
}

Status GraphBuilder::dispatch_indirect(std::string_view shader, const SpecConstants& spec, std::span<const Arg> args,
                                       const void* push, uint32_t push_bytes, TensorId counts, uint64_t offset) {
  return add_dispatch(Kind::kDispatchIndirect, shader, spec, args, push, push_bytes, {}, counts, offset);
}

void GraphBuilder::copy(TensorId src, uint64_t src_offset, TensorId dst, uint64_t dst_offset, uint64_t bytes) {
  if (!deferred_.is_ok()) return;
  Status s = check_tensor(src, src_offset, bytes, "copy source");
  if (s.is_ok()) s = check_tensor(dst, dst_offset, bytes, "copy destination");
  if (s.is_ok() && (src_offset % 4 || dst_offset % 4 || bytes % 4)) {
    s = Status(StatusCode::kInvalidArgument, "copy offsets and size must be multiples of 4");
  }
  add_transfer(s, Kind::kCopy, dst, dst_offset, bytes, src, src_offset, 0);
}

void GraphBuilder::fill(TensorId dst, uint64_t offset, uint64_t bytes, uint32_t value) {
  if (!deferred_.is_ok()) return;
  Status s = check_tensor(dst, offset, bytes, "fill");
  if (s.is_ok() && (offset % 4 || bytes % 4)) s = Status(StatusCode::kInvalidArgument, "fill offset and size must be multiples of 4");
  add_transfer(s, Kind::kFill, dst, offset, bytes, kNoTensor, 0, value);
}

void GraphBuilder::add_transfer(Status checks, Kind kind, TensorId dst, uint64_t dst_offset, uint64_t bytes,
                                TensorId src, uint64_t src_offset, uint32_t value) {
  if (!checks.is_ok()) {
    deferred_ = checks;
    return;
  }
  Command c;
  c.kind = kind;
  c.segment = current_segment_;
  c.stage = current_stage_;
  c.aux = src;
  c.aux_offset = src_offset;
  c.dst = dst;
  c.dst_offset = dst_offset;
  c.bytes = bytes;
  c.value = value;
  commands_.push_back(c);
}

Status GraphBuilder::place(std::vector<PlannedBlock>* blocks, uint64_t* activations_unplanned) {
  const DeviceLimits& lim = ctx_.limits();
  const uint64_t align =
      std::max({kTensorAlignment, lim.min_storage_offset_alignment, texel_alignment(lim)});

  // 1. Lifetimes in the global command order.
  auto touch = [&](TensorId t, int i) {
    TensorInfo& ti = tensors_[t];
    if (ti.first_use < 0) ti.first_use = i;
    ti.last_use = i;
  };
  // Commands are recorded per segment in segment order; number them that way.
  std::vector<uint32_t> order(commands_.size());
  {
    uint32_t n = 0;
    for (uint32_t s = 0; s < segments_.size(); ++s) {
      for (uint32_t i = 0; i < commands_.size(); ++i) {
        if (commands_[i].segment == s) order[n++] = i;
      }
    }
  }
  for (int pos = 0; pos < static_cast<int>(order.size()); ++pos) {
    const Command& c = commands_[order[pos]];
    for (uint32_t a = 0; a < c.arg_count; ++a) touch(args_[c.first_arg + a].tensor, pos);
    if (c.aux != kNoTensor) touch(c.aux, pos);
    if (c.dst != kNoTensor) touch(c.dst, pos);
  }

  // 2. Placement. Activations: planned arena (one block). Others: packed into blocks.
  {
    std::vector<plan::BufferRequest> reqs;
    std::vector<TensorId> ids;
    for (TensorId t = 0; t < tensors_.size(); ++t) {
      TensorInfo& ti = tensors_[t];
      if (ti.category != MemoryCategory::kActivations) continue;
      if (ti.first_use < 0) ti.first_use = ti.last_use = 0;  // declared, unused: still backed
      reqs.push_back({ti.bytes, ti.first_use, ti.last_use});
      ids.push_back(t);
    }
    EP_ASSIGN_OR_RETURN(plan::ArenaPlan p, plan::plan_greedy_by_size(reqs, align));
    *activations_unplanned = p.naive_bytes;
    if (p.arena_bytes > lim.max_allocation_bytes) {
      return Status::error(StatusCode::kOutOfMemory,
                           "activation arena of %llu bytes exceeds one allocation (%llu bytes) on this device",
                           static_cast<unsigned long long>(p.arena_bytes),
                           static_cast<unsigned long long>(lim.max_allocation_bytes));
    }
    if (!ids.empty()) {
      PlannedBlock b;
      b.bytes = std::max<uint64_t>(p.arena_bytes, align);
      b.category = MemoryCategory::kActivations;
      b.tensors = static_cast<uint32_t>(ids.size());
      blocks->push_back(b);
      for (size_t i = 0; i < ids.size(); ++i) {
        tensors_[ids[i]].block = static_cast<uint32_t>(blocks->size() - 1);
        tensors_[ids[i]].offset = p.offsets[i];
      }
    }
  }
  for (MemoryCategory cat : {MemoryCategory::kWeights, MemoryCategory::kState, MemoryCategory::kStaging}) {
    int open = -1;
    for (TensorInfo& ti : tensors_) {
      if (ti.category != cat) continue;
      const uint64_t size = align_up(std::max<uint64_t>(ti.bytes, 1), align);
      if (size > lim.max_allocation_bytes) {
        return Status::error(StatusCode::kOutOfMemory,
                             "tensor '%s' (%llu bytes) exceeds one allocation (%llu bytes): split it", ti.name.c_str(),
                             static_cast<unsigned long long>(ti.bytes),
                             static_cast<unsigned long long>(lim.max_allocation_bytes));
      }
      if (open < 0 || (*blocks)[open].bytes + size > lim.max_allocation_bytes) {
        PlannedBlock b;
        b.category = cat;
        blocks->push_back(b);
        open = static_cast<int>(blocks->size() - 1);
      }
      ti.block = static_cast<uint32_t>(open);
      ti.offset = (*blocks)[open].bytes;
      (*blocks)[open].bytes += size;
      (*blocks)[open].tensors += 1;
    }
  }
  return Status::ok();
}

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

Expected<MemoryPlan> GraphBuilder::plan() {
  EP_RETURN_IF_ERROR(deferred_);
  if (built_) return Status(StatusCode::kFailedPrecondition, "graph already built");
  built_ = true;
  MemoryPlan mp;
  mp.max_allocation_bytes = ctx_.limits().max_allocation_bytes;
  mp.max_binding_bytes = ctx_.limits().max_storage_buffer_range;
  // The upload window build() adds: the largest initial data up to 8 MiB. A plan declares
  // weights without their data; they are uploaded at build, so they count as initialised.
  uint64_t init_bytes = 0;
  for (const TensorInfo& t : tensors_) {
    if (t.init || t.produce || t.category == MemoryCategory::kWeights) init_bytes = std::max(init_bytes, t.bytes);
  }
  tensor("upload window", std::max<uint64_t>(std::min(init_bytes, kUploadWindowBytes), 1 << 16), MemoryCategory::kStaging);
  EP_RETURN_IF_ERROR(place(&mp.blocks, &mp.footprint.activations_unplanned_bytes));
  for (const PlannedBlock& b : mp.blocks) {
    mp.footprint.bytes[int(b.category)] += b.bytes;
    mp.footprint.blocks[int(b.category)] += 1;
  }
  for (const TensorInfo& t : tensors_) {
    uint64_t& m = mp.largest_tensor[int(t.category)];
    m = std::max(m, t.bytes);
  }
  mp.footprint.tensors = static_cast<uint32_t>(tensors_.size());
  for (const Command& c : commands_) {
    if (c.kind != Kind::kDispatch && c.kind != Kind::kDispatchIndirect) continue;
    ++mp.footprint.dispatches;
    ++mp.footprint.descriptor_sets;
    for (uint32_t b = 0; b < c.arg_count; ++b) {
      uint64_t range = 0;
      EP_RETURN_IF_ERROR(check_binding(c, b, &range));
      mp.largest_binding = std::max(mp.largest_binding, range);
      ++mp.bindings;
    }
  }
  return mp;
}

Expected<std::unique_ptr<Graph>> GraphBuilder::build() {
  EP_RETURN_IF_ERROR(deferred_);
  if (built_) return Status(StatusCode::kFailedPrecondition, "graph already built");
  built_ = true;
  const DeviceLimits& lim = ctx_.limits();

  // Every graph carries a small host-visible window for upload()/download() and initial data.
  uint64_t init_bytes = 0;
  for (const TensorInfo& t : tensors_) {
    if (t.init || t.produce) init_bytes = std::max(init_bytes, t.bytes);
  }
  const TensorId window = tensor("upload window", std::max<uint64_t>(std::min(init_bytes, kUploadWindowBytes), 1 << 16),
                                 MemoryCategory::kStaging);

  auto graph = std::unique_ptr<Graph>(new Graph(ctx_));
  Footprint& fp = graph->footprint_;
  {
    std::vector<PlannedBlock> planned;
    EP_RETURN_IF_ERROR(place(&planned, &fp.activations_unplanned_bytes));
    for (const PlannedBlock& p : planned) {
      Graph::Block b;
      b.bytes = p.bytes;
      b.category = p.category;
      graph->blocks_.push_back(b);
    }
  }

  // 3. Memory and buffers.
  VkDevice dev = ctx_.device();
  for (Graph::Block& b : graph->blocks_) {
    VkBufferCreateInfo bi{};
    bi.sType = VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO;
    bi.size = b.bytes;
    bi.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT | VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT |
               VK_BUFFER_USAGE_STORAGE_TEXEL_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT |
               VK_BUFFER_USAGE_INDIRECT_BUFFER_BIT;
    bi.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
    EP_ASSIGN_OR_RETURN(b.buffer, ctx_.create_buffer(bi, category_name(b.category)));
    VkMemoryRequirements req;
    vkGetBufferMemoryRequirements(dev, b.buffer, &req);
    EP_ASSIGN_OR_RETURN(uint32_t type, ctx_.find_memory_type(req.memoryTypeBits, is_host_visible_category(b.category)));
    VkMemoryAllocateInfo ai{};
    ai.sType = VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO;
    ai.allocationSize = req.size;
    ai.memoryTypeIndex = type;
    auto mem = ctx_.allocate_memory(ai, category_name(b.category));
    if (!mem) {
      return mem.status().with_context("allocating %llu bytes of %s memory",
                                       static_cast<unsigned long long>(req.size), category_name(b.category));
    }
    b.memory = *mem;
    EP_VK_RETURN_IF_ERROR(vkBindBufferMemory(dev, b.buffer, b.memory, 0), "vkBindBufferMemory");
    const VkMemoryPropertyFlags flags = ctx_.memory_properties().memoryTypes[type].propertyFlags;
    if ((flags & VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT) && (flags & VK_MEMORY_PROPERTY_HOST_COHERENT_BIT)) {
      void* p = nullptr;
      EP_VK_RETURN_IF_ERROR(vkMapMemory(dev, b.memory, 0, VK_WHOLE_SIZE, 0, &p), "vkMapMemory");
      b.mapped = static_cast<uint8_t*>(p);
    }
    const int c = static_cast<int>(b.category);
    fp.bytes[c] += b.bytes;
    fp.blocks[c] += 1;
  }
  fp.tensors = static_cast<uint32_t>(tensors_.size());

  // 4. Command pool, fence, timestamps, descriptor sets.
  VkCommandPoolCreateInfo cpi{};
  cpi.sType = VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO;
  cpi.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  cpi.queueFamilyIndex = ctx_.queue_family();
  EP_ASSIGN_OR_RETURN(graph->pool_, ctx_.create_command_pool(cpi, "command pool"));
  VkFenceCreateInfo fi{};
  fi.sType = VK_STRUCTURE_TYPE_FENCE_CREATE_INFO;
  EP_ASSIGN_OR_RETURN(graph->fence_, ctx_.create_fence(fi, "fence"));
  std::vector<VkCommandBuffer> cmds(segments_.size() + 1);
  VkCommandBufferAllocateInfo cai{};
  cai.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO;
  cai.commandPool = graph->pool_;
  cai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  cai.commandBufferCount = static_cast<uint32_t>(cmds.size());
  EP_RETURN_IF_ERROR(ctx_.allocate_command_buffers(cai, cmds.data(), "command buffers"));
  graph->transfer_cmd_ = cmds.back();

  const bool timestamps = lim.timestamps && !stages_.empty();
  if (timestamps) {
    VkQueryPoolCreateInfo qi{};
    qi.sType = VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO;
    qi.queryType = VK_QUERY_TYPE_TIMESTAMP;
    qi.queryCount = static_cast<uint32_t>(stages_.size() * 2);
    EP_ASSIGN_OR_RETURN(graph->query_pool_, ctx_.create_query_pool(qi, "timestamp queries"));
  }
  graph->timings_.resize(stages_.size());
  if (profile_) graph->profile_ms_.assign(stages_.size(), 0.0);
  for (size_t i = 0; i < stages_.size(); ++i) graph->timings_[i] = {stages_[i].name, stages_[i].segment, 0.0};
  graph->query_results_.resize(stages_.size() * 2);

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
  std::vector<VkDescriptorSet> sets(commands_.size(), VK_NULL_HANDLE);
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
    EP_ASSIGN_OR_RETURN(graph->descriptor_pool_, ctx_.create_descriptor_pool(dpi, "descriptor pool"));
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
      sai.descriptorPool = graph->descriptor_pool_;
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
            vi.buffer = graph->blocks_[ti.block].buffer;
            vi.format = uint_texels ? VK_FORMAT_R32G32B32A32_UINT : VK_FORMAT_R32G32B32A32_SFLOAT;
            vi.offset = offset;
            vi.range = texels_in_range * 16;
            EP_ASSIGN_OR_RETURN(VkBufferView view, ctx_.create_buffer_view(vi, "texel buffer view"));
            graph->buffer_views_.push_back(view);
            it = views.emplace(key, view).first;
          }
          texels.push_back(it->second);
          w.pTexelBufferView = &texels.back();
          writes.push_back(w);
          continue;
        }
        const uint64_t offset = ti.offset + a.offset;
        infos.push_back({graph->blocks_[ti.block].buffer, offset, range});
        w.pBufferInfo = &infos.back();
        writes.push_back(w);
      }
      alloc::ScopeGuard driver_scope(alloc::Scope::kDriver);
      vkUpdateDescriptorSets(dev, static_cast<uint32_t>(writes.size()), writes.data(), 0, nullptr);
    }
  }
  fp.descriptor_sets = n_sets;
  fp.texel_views = static_cast<uint32_t>(graph->buffer_views_.size());

  graph->tensors_ = tensors_;
  for (TensorInfo& ti : graph->tensors_) ti.produce = nullptr;  // the builder's copies produce, once
  graph->upload_window_ = window;

  // 5. Every block starts zeroed (Vulkan does not clear new memory; state such as running sums
  // and counters relies on it), then initial data (weights, initial state) goes through the
  // upload window.
  EP_RETURN_IF_ERROR(graph->zero_blocks());
  for (TensorId t = 0; t < tensors_.size(); ++t) {
    TensorInfo& ti = tensors_[t];
    if (ti.produce) {
      std::vector<uint8_t> bytes(ti.bytes);  // start-up only; freed before the next tensor
      EP_RETURN_IF_ERROR(ti.produce(bytes).with_context("producing '%s'", ti.name.c_str()));
      ti.produce = nullptr;  // what it captured (packed weights shared by chunks) goes now
      EP_RETURN_IF_ERROR(graph->upload(t, bytes.data(), ti.bytes).with_context("uploading '%s'", ti.name.c_str()));
      continue;
    }
    if (!ti.init) continue;
    EP_RETURN_IF_ERROR(graph->upload(t, ti.init, ti.bytes).with_context("uploading '%s'", ti.name.c_str()));
  }

  // 6. Recording, with barriers only on real hazards.
  const VkMemoryBarrier full_barrier{
      VK_STRUCTURE_TYPE_MEMORY_BARRIER, nullptr, VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT,
      VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT |
          VK_ACCESS_INDIRECT_COMMAND_READ_BIT | VK_ACCESS_UNIFORM_READ_BIT};
  const VkPipelineStageFlags src_stages = VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT;
  const VkPipelineStageFlags dst_stages =
      VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT | VK_PIPELINE_STAGE_DRAW_INDIRECT_BIT;

  std::vector<Range> pending_reads, pending_writes;
  auto range_of = [&](TensorId t, uint64_t off, uint64_t bytes) {
    const TensorInfo& ti = tensors_[t];
    const uint64_t n = bytes == kWholeTensor ? ti.bytes - off : bytes;
    return Range{ti.block, ti.offset + off, ti.offset + off + n};
  };
  uint32_t query = 0;
  for (uint32_t s = 0; s < segments_.size(); ++s) {
    Graph::Segment seg;
    seg.name = segments_[s];
    seg.cmd = cmds[s];
    alloc::ScopeGuard driver_scope(alloc::Scope::kDriver);
    VkCommandBufferBeginInfo bi{};
    bi.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO;
    EP_VK_RETURN_IF_ERROR(vkBeginCommandBuffer(seg.cmd, &bi), "vkBeginCommandBuffer");
    seg.first_query = query;
    for (const Stage& st : stages_) seg.query_count += st.segment == s ? 2 : 0;
    if (timestamps && seg.query_count) vkCmdResetQueryPool(seg.cmd, graph->query_pool_, seg.first_query, seg.query_count);
    // Work of earlier submissions is complete and visible from here (host writes made before
    // the submit are visible by the submission itself).
    VkMemoryBarrier host_in = full_barrier;
    vkCmdPipelineBarrier(seg.cmd, src_stages, dst_stages, 0, 1, &host_in, 0, nullptr, 0, nullptr);
    pending_reads.clear();
    pending_writes.clear();
    VkPipeline bound = VK_NULL_HANDLE;
    int open_stage = -1;
    auto close_stage = [&]() {
      if (open_stage >= 0 && timestamps) {
        vkCmdWriteTimestamp(seg.cmd, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, graph->query_pool_, 2 * open_stage + 1);
      }
      open_stage = -1;
    };
    for (uint32_t i = 0; i < commands_.size(); ++i) {
      const Command& c = commands_[i];
      if (c.segment != s) continue;
      if (c.stage != open_stage) {
        close_stage();
        if (c.stage >= 0 && timestamps) {
          vkCmdWriteTimestamp(seg.cmd, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, graph->query_pool_, 2 * c.stage);
        }
        open_stage = c.stage;
      }
      // Hazards against the accesses since the last barrier.
      Range reads[ShaderInterface::kMaxBindings + 1], writes[ShaderInterface::kMaxBindings + 1];
      uint32_t nr = 0, nw = 0;
      if (c.kind == Kind::kCopy) {
        reads[nr++] = range_of(c.aux, c.aux_offset, c.bytes);
        writes[nw++] = range_of(c.dst, c.dst_offset, c.bytes);
      } else if (c.kind == Kind::kFill) {
        writes[nw++] = range_of(c.dst, c.dst_offset, c.bytes);
      } else {
        for (uint32_t a = 0; a < c.arg_count; ++a) {
          const Arg& arg = args_[c.first_arg + a];
          const Range r = range_of(arg.tensor, arg.offset, arg.range);
          if (static_cast<uint8_t>(arg.access) & static_cast<uint8_t>(Access::kRead)) reads[nr++] = r;
          if (static_cast<uint8_t>(arg.access) & static_cast<uint8_t>(Access::kWrite)) writes[nw++] = r;
        }
        if (c.kind == Kind::kDispatchIndirect) reads[nr++] = range_of(c.aux, c.aux_offset, 12);
      }
      bool hazard = false;
      for (uint32_t r = 0; r < nr && !hazard; ++r) {
        for (const Range& w : pending_writes) hazard |= reads[r].overlaps(w);
      }
      for (uint32_t w = 0; w < nw && !hazard; ++w) {
        for (const Range& p : pending_writes) hazard |= writes[w].overlaps(p);
        for (const Range& p : pending_reads) hazard |= writes[w].overlaps(p);
      }
      if (hazard) {
        vkCmdPipelineBarrier(seg.cmd, src_stages, dst_stages, 0, 1, &full_barrier, 0, nullptr, 0, nullptr);
        ++seg.barriers;
        pending_reads.clear();
        pending_writes.clear();
      }
      pending_reads.insert(pending_reads.end(), reads, reads + nr);
      pending_writes.insert(pending_writes.end(), writes, writes + nw);

      switch (c.kind) {
        case Kind::kDispatch:
        case Kind::kDispatchIndirect:
          if (bound != c.kernel->pipeline) {
            vkCmdBindPipeline(seg.cmd, VK_PIPELINE_BIND_POINT_COMPUTE, c.kernel->pipeline);
            bound = c.kernel->pipeline;
          }
          vkCmdBindDescriptorSets(seg.cmd, VK_PIPELINE_BIND_POINT_COMPUTE, c.kernel->layout, 0, 1, &sets[i], 0, nullptr);
          if (c.push_bytes) {
            vkCmdPushConstants(seg.cmd, c.kernel->layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, c.push_bytes,
                               push_data_.data() + c.push_offset);
          }
          if (c.kind == Kind::kDispatch) {
            vkCmdDispatch(seg.cmd, c.groups.x, c.groups.y, c.groups.z);
          } else {
            const TensorInfo& ct = tensors_[c.aux];
            vkCmdDispatchIndirect(seg.cmd, graph->blocks_[ct.block].buffer, ct.offset + c.aux_offset);
          }
          ++fp.dispatches;
          break;
        case Kind::kCopy: {
          const TensorInfo& st = tensors_[c.aux];
          const TensorInfo& dt = tensors_[c.dst];
          VkBufferCopy region{st.offset + c.aux_offset, dt.offset + c.dst_offset, c.bytes};
          vkCmdCopyBuffer(seg.cmd, graph->blocks_[st.block].buffer, graph->blocks_[dt.block].buffer, 1, &region);
          break;
        }
        case Kind::kFill: {
          const TensorInfo& dt = tensors_[c.dst];
          vkCmdFillBuffer(seg.cmd, graph->blocks_[dt.block].buffer, dt.offset + c.dst_offset, c.bytes, c.value);
          break;
        }
      }
    }
    close_stage();
    // A stage that recorded no command still gets its two timestamps (an unwritten query
    // would make the whole segment's results "not ready").
    if (timestamps) {
      for (size_t st = 0; st < stages_.size(); ++st) {
        if (stages_[st].segment != s) continue;
        bool used = false;
        for (const Command& c : commands_) used |= c.segment == s && c.stage == static_cast<int>(st);
        if (used) continue;
        vkCmdWriteTimestamp(seg.cmd, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, graph->query_pool_, 2 * uint32_t(st));
        vkCmdWriteTimestamp(seg.cmd, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, graph->query_pool_, 2 * uint32_t(st) + 1);
      }
    }
    const VkMemoryBarrier to_host{VK_STRUCTURE_TYPE_MEMORY_BARRIER, nullptr,
                                  VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT, VK_ACCESS_HOST_READ_BIT};
    vkCmdPipelineBarrier(seg.cmd, src_stages, VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &to_host, 0, nullptr, 0, nullptr);
    EP_VK_RETURN_IF_ERROR(vkEndCommandBuffer(seg.cmd), "vkEndCommandBuffer");
    query += seg.query_count;
    fp.barriers += seg.barriers;
    graph->segments_.push_back(std::move(seg));
  }
  return graph;
}

Graph::~Graph() {
  if (profile_runs_ && !profile_ms_.empty()) {
    std::vector<std::pair<std::string, double>> by_name;
    for (size_t i = 0; i < timings_.size(); ++i) {
      auto it = std::find_if(by_name.begin(), by_name.end(), [&](const auto& p) { return p.first == timings_[i].name; });
      if (it == by_name.end()) by_name.push_back({timings_[i].name, profile_ms_[i]});
      else it->second += profile_ms_[i];
    }
    std::sort(by_name.begin(), by_name.end(), [](const auto& a, const auto& b) { return a.second > b.second; });
    double total = 0;
    for (const auto& p : by_name) total += p.second;
    std::fprintf(stderr, "EP_PROFILE_DISPATCHES: %llu runs, %.1f ms of GPU time per run; by stage/kernel (ms per run):\n",
                 static_cast<unsigned long long>(profile_runs_), total / double(profile_runs_));
    for (size_t i = 0; i < by_name.size() && i < 60; ++i) {
      std::fprintf(stderr, "  %9.2f  %5.1f%%  %s\n", by_name[i].second / double(profile_runs_),
                   total > 0 ? 100.0 * by_name[i].second / total : 0.0, by_name[i].first.c_str());
    }
  }
  VkDevice dev = ctx_.device();
  vkDeviceWaitIdle(dev);
  if (fence_) vkDestroyFence(dev, fence_, nullptr);
  if (query_pool_) vkDestroyQueryPool(dev, query_pool_, nullptr);
  if (descriptor_pool_) vkDestroyDescriptorPool(dev, descriptor_pool_, nullptr);
  if (pool_) vkDestroyCommandPool(dev, pool_, nullptr);
  for (VkBufferView v : buffer_views_) vkDestroyBufferView(dev, v, nullptr);
  for (Block& b : blocks_) {
    if (b.buffer) vkDestroyBuffer(dev, b.buffer, nullptr);
    if (b.memory) vkFreeMemory(dev, b.memory, nullptr);
  }
}

Status Graph::run(uint32_t s) {
  if (s >= segments_.size()) return Status::error(StatusCode::kInvalidArgument, "no segment %u", s);
  Segment& seg = segments_[s];
  EP_RETURN_IF_ERROR(ctx_.submit_and_wait(seg.cmd, fence_).with_context("running segment '%s'", seg.name.c_str()));
  if (query_pool_ && seg.query_count) {
    alloc::ScopeGuard driver_scope(alloc::Scope::kDriver);
    VkResult r = vkGetQueryPoolResults(ctx_.device(), query_pool_, seg.first_query, seg.query_count,
                                       seg.query_count * sizeof(uint64_t), query_results_.data() + seg.first_query,
                                       sizeof(uint64_t), VK_QUERY_RESULT_64_BIT);
    if (r == VK_SUCCESS) {
      const double period = ctx_.limits().timestamp_period_ns;
      for (size_t i = 0; i < timings_.size(); ++i) {
        if (timings_[i].segment != s) continue;
        const uint64_t t0 = query_results_[2 * i], t1 = query_results_[2 * i + 1];
        timings_[i].gpu_ms = t1 >= t0 ? static_cast<double>(t1 - t0) * period * 1e-6 : 0.0;
        if (i < profile_ms_.size()) profile_ms_[i] += timings_[i].gpu_ms;
      }
      if (!profile_ms_.empty()) ++profile_runs_;
    }
  }
  return Status::ok();
}

Status Graph::run_all() {
  for (uint32_t s = 0; s < segments_.size(); ++s) EP_RETURN_IF_ERROR(run(s));
  return Status::ok();
}

void* Graph::host_pointer(TensorId t) const {
  if (t >= tensors_.size()) return nullptr;
  const Block& b = blocks_[tensors_[t].block];
  return b.mapped ? b.mapped + tensors_[t].offset : nullptr;
}

Status Graph::write(TensorId t, const void* data, uint64_t bytes, uint64_t offset) {
  auto* p = static_cast<uint8_t*>(host_pointer(t));
  if (!p) return Status(StatusCode::kInvalidArgument, "write: tensor is not host-visible");
  if (offset > tensors_[t].bytes || bytes > tensors_[t].bytes - offset) {
    return Status::error(StatusCode::kOutOfRange, "write: %llu bytes at %llu outside '%s'",
                         static_cast<unsigned long long>(bytes), static_cast<unsigned long long>(offset),
                         tensors_[t].name.c_str());
  }
  std::memcpy(p + offset, data, bytes);
  return Status::ok();
}

Status Graph::read(TensorId t, void* data, uint64_t bytes, uint64_t offset) const {
  const auto* p = static_cast<const uint8_t*>(host_pointer(t));
  if (!p) return Status(StatusCode::kInvalidArgument, "read: tensor is not host-visible");
  if (offset > tensors_[t].bytes || bytes > tensors_[t].bytes - offset) {
    return Status::error(StatusCode::kOutOfRange, "read: %llu bytes at %llu outside '%s'",
                         static_cast<unsigned long long>(bytes), static_cast<unsigned long long>(offset),
                         tensors_[t].name.c_str());
  }
  std::memcpy(data, p + offset, bytes);
  return Status::ok();
}

Status Graph::zero_blocks() {
  alloc::ScopeGuard driver_scope(alloc::Scope::kDriver);
  VkCommandBufferBeginInfo bi{};
  bi.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO;
  bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  EP_VK_RETURN_IF_ERROR(vkBeginCommandBuffer(transfer_cmd_, &bi), "vkBeginCommandBuffer");
  for (const Block& b : blocks_) vkCmdFillBuffer(transfer_cmd_, b.buffer, 0, VK_WHOLE_SIZE, 0);
  const VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER, nullptr, VK_ACCESS_TRANSFER_WRITE_BIT,
                           VK_ACCESS_HOST_READ_BIT | VK_ACCESS_HOST_WRITE_BIT | VK_ACCESS_SHADER_READ_BIT |
                               VK_ACCESS_TRANSFER_WRITE_BIT | VK_ACCESS_TRANSFER_READ_BIT};
  vkCmdPipelineBarrier(transfer_cmd_, VK_PIPELINE_STAGE_TRANSFER_BIT,
                       VK_PIPELINE_STAGE_HOST_BIT | VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
                       0, 1, &mb, 0, nullptr, 0, nullptr);
  EP_VK_RETURN_IF_ERROR(vkEndCommandBuffer(transfer_cmd_), "vkEndCommandBuffer");
  return ctx_.submit_and_wait(transfer_cmd_, fence_);
}

Status Graph::upload(TensorId t, const void* data, uint64_t bytes, uint64_t offset) {
  return transfer(t, const_cast<void*>(data), bytes, offset, true);
}

Status Graph::download(TensorId t, void* data, uint64_t bytes, uint64_t offset) {
  return transfer(t, data, bytes, offset, false);
}

Status Graph::transfer(TensorId t, void* host, uint64_t bytes, uint64_t offset, bool to_device) {
  if (t >= tensors_.size()) return Status(StatusCode::kInvalidArgument, "transfer: unknown tensor");
  const auto& ti = tensors_[t];
  if (offset > ti.bytes || bytes > ti.bytes - offset) {
    return Status::error(StatusCode::kOutOfRange, "transfer: %llu bytes at %llu outside '%s'",
                         static_cast<unsigned long long>(bytes), static_cast<unsigned long long>(offset), ti.name.c_str());
  }
  if (uint8_t* p = static_cast<uint8_t*>(host_pointer(t))) {  // unified memory: no copy command needed
    if (to_device) std::memcpy(p + offset, host, bytes);
    else std::memcpy(host, p + offset, bytes);
    return Status::ok();
  }
  if (offset % 4 || bytes % 4) return Status(StatusCode::kInvalidArgument, "transfer: offset and size must be multiples of 4");
  const auto& wi = tensors_[upload_window_];
  const Block& wb = blocks_[wi.block];
  const Block& tb = blocks_[ti.block];
  auto* host_bytes = static_cast<uint8_t*>(host);
  for (uint64_t done = 0; done < bytes;) {
    const uint64_t n = std::min(bytes - done, wi.bytes);
    if (to_device) std::memcpy(wb.mapped + wi.offset, host_bytes + done, n);
    {
      alloc::ScopeGuard driver_scope(alloc::Scope::kDriver);
      VkCommandBufferBeginInfo bi{};
      bi.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO;
      bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
      EP_VK_RETURN_IF_ERROR(vkBeginCommandBuffer(transfer_cmd_, &bi), "vkBeginCommandBuffer");
      VkBufferCopy region = to_device ? VkBufferCopy{wi.offset, ti.offset + offset + done, n}
                                      : VkBufferCopy{ti.offset + offset + done, wi.offset, n};
      vkCmdCopyBuffer(transfer_cmd_, to_device ? wb.buffer : tb.buffer, to_device ? tb.buffer : wb.buffer, 1, &region);
      const VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER, nullptr, VK_ACCESS_TRANSFER_WRITE_BIT,
                               VK_ACCESS_HOST_READ_BIT | VK_ACCESS_SHADER_READ_BIT};
      vkCmdPipelineBarrier(transfer_cmd_, VK_PIPELINE_STAGE_TRANSFER_BIT,
                           VK_PIPELINE_STAGE_HOST_BIT | VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 1, &mb, 0, nullptr, 0,
                           nullptr);
      EP_VK_RETURN_IF_ERROR(vkEndCommandBuffer(transfer_cmd_), "vkEndCommandBuffer");
    }
    EP_RETURN_IF_ERROR(ctx_.submit_and_wait(transfer_cmd_, fence_));
    if (!to_device) std::memcpy(host_bytes + done, wb.mapped + wi.offset, n);
    done += n;
  }
  return Status::ok();
}

}  // namespace ep::vk
