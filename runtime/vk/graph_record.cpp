// Command recording for a graph: the command pool, fence and timestamp queries, then every
// segment's command buffer with a barrier wherever the hazard tracker finds one.
#include <vector>

#include "embodied/core/alloc_stats.h"
#include "embodied/vk/graph.h"
#include "embodied/vk/hazard_tracker.h"
#include "embodied/vk/vk_status.h"

namespace ep::vk {

Status GraphBuilder::create_command_objects(Graph& graph, bool timestamps, std::vector<VkCommandBuffer>* cmds_out) {
  VkCommandPoolCreateInfo cpi{};
  cpi.sType = VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO;
  cpi.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  cpi.queueFamilyIndex = ctx_.queue_family();
  EP_ASSIGN_OR_RETURN(graph.pool_, ctx_.create_command_pool(cpi, "command pool"));
  VkFenceCreateInfo fi{};
  fi.sType = VK_STRUCTURE_TYPE_FENCE_CREATE_INFO;
  EP_ASSIGN_OR_RETURN(graph.fence_, ctx_.create_fence(fi, "fence"));
  // One command buffer per segment, and the last for Graph's transfers.
  std::vector<VkCommandBuffer> cmds(segments_.size() + 1);
  VkCommandBufferAllocateInfo cai{};
  cai.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO;
  cai.commandPool = graph.pool_;
  cai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  cai.commandBufferCount = static_cast<uint32_t>(cmds.size());
  EP_RETURN_IF_ERROR(ctx_.allocate_command_buffers(cai, cmds.data(), "command buffers"));
  graph.transfer_cmd_ = cmds.back();
  *cmds_out = std::move(cmds);

  if (timestamps) {
    VkQueryPoolCreateInfo qi{};
    qi.sType = VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO;
    qi.queryType = VK_QUERY_TYPE_TIMESTAMP;
    qi.queryCount = static_cast<uint32_t>(stages_.size() * 2);
    EP_ASSIGN_OR_RETURN(graph.query_pool_, ctx_.create_query_pool(qi, "timestamp queries"));
  }
  graph.timings_.resize(stages_.size());
  if (profile_) graph.profile_ms_.assign(stages_.size(), 0.0);
  for (size_t i = 0; i < stages_.size(); ++i) graph.timings_[i] = {stages_[i].name, stages_[i].segment, 0.0};
  graph.query_results_.resize(stages_.size() * 2);
  return Status::ok();
}

Status GraphBuilder::record_segments(Graph& graph, std::span<const VkCommandBuffer> cmds,
                                     std::span<const VkDescriptorSet> sets, bool timestamps) {
  Footprint& fp = graph.footprint_;
  const VkMemoryBarrier full_barrier{
      VK_STRUCTURE_TYPE_MEMORY_BARRIER, nullptr, VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT,
      VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT |
          VK_ACCESS_INDIRECT_COMMAND_READ_BIT | VK_ACCESS_UNIFORM_READ_BIT};
  const VkPipelineStageFlags src_stages = VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT;
  const VkPipelineStageFlags dst_stages =
      VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT | VK_PIPELINE_STAGE_DRAW_INDIRECT_BIT;

  auto range_of = [&](TensorId t, uint64_t off, uint64_t bytes) {
    const TensorInfo& ti = tensors_[t];
    const uint64_t n = bytes == kWholeTensor ? ti.bytes - off : bytes;
    return BufferRange{ti.block, ti.offset + off, ti.offset + off + n};
  };
  // The byte ranges command `c` reads and writes: its bindings by their access, an indirect
  // dispatch's counts, a transfer's source and destination.
  BufferRange reads[ShaderInterface::kMaxBindings + 1], writes[ShaderInterface::kMaxBindings + 1];
  uint32_t nr = 0, nw = 0;
  auto collect_accesses = [&](const Command& c) {
    nr = nw = 0;
    if (c.kind == Kind::kCopy) {
      reads[nr++] = range_of(c.aux, c.aux_offset, c.bytes);
      writes[nw++] = range_of(c.dst, c.dst_offset, c.bytes);
    } else if (c.kind == Kind::kFill) {
      writes[nw++] = range_of(c.dst, c.dst_offset, c.bytes);
    } else {
      for (uint32_t a = 0; a < c.arg_count; ++a) {
        const Arg& arg = args_[c.first_arg + a];
        const BufferRange r = range_of(arg.tensor, arg.offset, arg.range);
        if (static_cast<uint8_t>(arg.access) & static_cast<uint8_t>(Access::kRead)) reads[nr++] = r;
        if (static_cast<uint8_t>(arg.access) & static_cast<uint8_t>(Access::kWrite)) writes[nw++] = r;
      }
      if (c.kind == Kind::kDispatchIndirect) reads[nr++] = range_of(c.aux, c.aux_offset, 12);
    }
  };
  HazardTracker hazards;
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
    if (timestamps && seg.query_count) vkCmdResetQueryPool(seg.cmd, graph.query_pool_, seg.first_query, seg.query_count);
    // Work of earlier submissions is complete and visible from here (host writes made before
    // the submit are visible by the submission itself).
    VkMemoryBarrier host_in = full_barrier;
    vkCmdPipelineBarrier(seg.cmd, src_stages, dst_stages, 0, 1, &host_in, 0, nullptr, 0, nullptr);
    hazards.barrier();
    VkPipeline bound = VK_NULL_HANDLE;
    int open_stage = -1;
    auto close_stage = [&]() {
      if (open_stage >= 0 && timestamps) {
        vkCmdWriteTimestamp(seg.cmd, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, graph.query_pool_, 2 * open_stage + 1);
      }
      open_stage = -1;
    };
    for (uint32_t i = 0; i < commands_.size(); ++i) {
      const Command& c = commands_[i];
      if (c.segment != s) continue;
      if (c.stage != open_stage) {
        close_stage();
        if (c.stage >= 0 && timestamps) {
          vkCmdWriteTimestamp(seg.cmd, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, graph.query_pool_, 2 * c.stage);
        }
        open_stage = c.stage;
      }
      collect_accesses(c);
      if (hazards.access({reads, nr}, {writes, nw})) {
        vkCmdPipelineBarrier(seg.cmd, src_stages, dst_stages, 0, 1, &full_barrier, 0, nullptr, 0, nullptr);
        ++seg.barriers;
      }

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
            vkCmdDispatchIndirect(seg.cmd, graph.blocks_[ct.block].buffer, ct.offset + c.aux_offset);
          }
          ++fp.dispatches;
          break;
        case Kind::kCopy: {
          const TensorInfo& st = tensors_[c.aux];
          const TensorInfo& dt = tensors_[c.dst];
          VkBufferCopy region{st.offset + c.aux_offset, dt.offset + c.dst_offset, c.bytes};
          vkCmdCopyBuffer(seg.cmd, graph.blocks_[st.block].buffer, graph.blocks_[dt.block].buffer, 1, &region);
          break;
        }
        case Kind::kFill: {
          const TensorInfo& dt = tensors_[c.dst];
          vkCmdFillBuffer(seg.cmd, graph.blocks_[dt.block].buffer, dt.offset + c.dst_offset, c.bytes, c.value);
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
        vkCmdWriteTimestamp(seg.cmd, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, graph.query_pool_, 2 * uint32_t(st));
        vkCmdWriteTimestamp(seg.cmd, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, graph.query_pool_, 2 * uint32_t(st) + 1);
      }
    }
    const VkMemoryBarrier to_host{VK_STRUCTURE_TYPE_MEMORY_BARRIER, nullptr,
                                  VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT, VK_ACCESS_HOST_READ_BIT};
    vkCmdPipelineBarrier(seg.cmd, src_stages, VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &to_host, 0, nullptr, 0, nullptr);
    EP_VK_RETURN_IF_ERROR(vkEndCommandBuffer(seg.cmd), "vkEndCommandBuffer");
    query += seg.query_count;
    fp.barriers += seg.barriers;
    graph.segments_.push_back(std::move(seg));
  }
  return Status::ok();
}

}  // namespace ep::vk
