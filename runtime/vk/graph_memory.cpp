// Memory placement of a graph: tensor lifetimes, the activation arena and the packed blocks
// (GraphBuilder::place), their VkBuffer and VkDeviceMemory, and the initial data uploaded
// into them.
#include <algorithm>
#include <vector>

#include "embodied/core/alloc_stats.h"
#include "embodied/plan/lifetime_planner.h"
#include "embodied/vk/graph.h"
#include "embodied/vk/graph_limits.h"
#include "embodied/vk/vk_status.h"

namespace ep::vk {
namespace {

uint64_t align_up(uint64_t v, uint64_t a) { return (v + a - 1) / a * a; }

bool is_host_visible_category(MemoryCategory c) { return c == MemoryCategory::kStaging; }

}  // namespace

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

Status GraphBuilder::allocate_blocks(Graph& graph) {
  Footprint& fp = graph.footprint_;
  {
    std::vector<PlannedBlock> planned;
    EP_RETURN_IF_ERROR(place(&planned, &fp.activations_unplanned_bytes));
    for (const PlannedBlock& p : planned) {
      Graph::Block b;
      b.bytes = p.bytes;
      b.category = p.category;
      graph.blocks_.push_back(b);
    }
  }
  VkDevice dev = ctx_.device();
  for (Graph::Block& b : graph.blocks_) {
    VkBufferCreateInfo bi{};
    bi.sType = VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO;
    bi.size = b.bytes;
    bi.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT | VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT |
               VK_BUFFER_USAGE_STORAGE_TEXEL_BUFFER_BIT |
               VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT |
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
  return Status::ok();
}

Status GraphBuilder::upload_initial_data(Graph& graph, uint64_t window_bytes) {
  // Every block starts zeroed (Vulkan does not clear new memory; state such as running sums
  // and counters relies on it), then initial data (weights, initial state) goes through the
  // upload window.
  EP_RETURN_IF_ERROR(graph.zero_blocks());
  // A produced tensor comes in pieces of whole units filling the window (one unit when a unit is
  // larger), all through one host buffer: the host holds one piece, never a whole layer.
  auto piece_bytes = [window_bytes](const TensorInfo& ti) {
    const uint64_t piece = std::max<uint64_t>(window_bytes / ti.unit, 1) * ti.unit;
    return std::min(piece, ti.bytes);
  };
  uint64_t staging_bytes = 0;
  for (const TensorInfo& ti : tensors_) {
    if (ti.produce) staging_bytes = std::max(staging_bytes, piece_bytes(ti));
  }
  std::vector<uint8_t> staging(staging_bytes);  // start-up only; freed on return
  graph.footprint_.init_staging_host_bytes = staging_bytes;
  for (TensorId t = 0; t < tensors_.size(); ++t) {
    TensorInfo& ti = tensors_[t];
    if (ti.produce) {
      const uint64_t piece = piece_bytes(ti);
      for (uint64_t offset = 0; offset < ti.bytes; offset += piece) {
        const std::span<uint8_t> bytes(staging.data(), std::min(piece, ti.bytes - offset));
        EP_RETURN_IF_ERROR(ti.produce(offset, bytes).with_context("producing '%s'", ti.name.c_str()));
        EP_RETURN_IF_ERROR(graph.upload(t, bytes.data(), bytes.size(), offset).with_context("uploading '%s'", ti.name.c_str()));
      }
      ti.produce = nullptr;  // what it captured (a layer's staged source) goes now
      continue;
    }
    if (!ti.init) continue;
    EP_RETURN_IF_ERROR(graph.upload(t, ti.init, ti.bytes).with_context("uploading '%s'", ti.name.c_str()));
  }
  return Status::ok();
}

}  // namespace ep::vk
