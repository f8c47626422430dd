#include "embodied/vk/graph.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "embodied/core/alloc_stats.h"
#include "embodied/vk/graph_limits.h"
#include "embodied/vk/vk_status.h"

namespace ep::vk {

namespace {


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
  profile_ = ctx.options().profile_dispatches;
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

TensorId GraphBuilder::tensor(std::string_view name, uint64_t bytes, MemoryCategory category, uint64_t unit,
                              PieceProducer produce) {
  const TensorId id = tensor(name, bytes, category, nullptr);
  tensors_[id].produce = std::move(produce);
  tensors_[id].unit = unit ? unit : bytes;
  return id;
}

uint64_t GraphBuilder::window_bytes(bool count_planned_weights) const {
  // The largest initial data up to the window's size; at least 64 KiB for upload()/download().
  // A plan declares weights without their data; they are uploaded at build, so they count.
  uint64_t init_bytes = 0;
  for (const TensorInfo& t : tensors_) {
    if (t.init || t.produce || (count_planned_weights && t.category == MemoryCategory::kWeights)) {
      init_bytes = std::max(init_bytes, t.bytes);
    }
  }
  return std::max<uint64_t>(std::min(init_bytes, upload_window_bytes_), std::min<uint64_t>(upload_window_bytes_, 1 << 16));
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

Expected<MemoryPlan> GraphBuilder::plan() {
  EP_RETURN_IF_ERROR(deferred_);
  if (built_) return Status(StatusCode::kFailedPrecondition, "graph already built");
  built_ = true;
  MemoryPlan mp;
  mp.max_allocation_bytes = ctx_.limits().max_allocation_bytes;
  mp.max_binding_bytes = ctx_.limits().max_storage_buffer_range;
  tensor("upload window", window_bytes(true), MemoryCategory::kStaging);  // the one build() adds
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

  // Every graph carries a small host-visible window for upload()/download() and initial data.
  const uint64_t window_size = window_bytes(false);
  const TensorId window = tensor("upload window", window_size, MemoryCategory::kStaging);

  auto graph = std::unique_ptr<Graph>(new Graph(ctx_));
  EP_RETURN_IF_ERROR(allocate_blocks(*graph));
  const bool timestamps = ctx_.limits().timestamps && !stages_.empty();
  std::vector<VkCommandBuffer> cmds;
  EP_RETURN_IF_ERROR(create_command_objects(*graph, timestamps, &cmds));
  std::vector<VkDescriptorSet> sets;
  EP_RETURN_IF_ERROR(create_descriptor_sets(*graph, &sets));

  graph->tensors_ = tensors_;
  for (TensorInfo& ti : graph->tensors_) ti.produce = nullptr;  // the builder's copies produce, once
  graph->upload_window_ = window;
  EP_RETURN_IF_ERROR(upload_initial_data(*graph, window_size));
  EP_RETURN_IF_ERROR(record_segments(*graph, cmds, sets, timestamps));
  return graph;
}

ProfileReport Graph::profile_report() const {
  ProfileReport r;
  if (!profile_runs_ || profile_ms_.empty()) return r;
  r.runs = profile_runs_;
  for (size_t i = 0; i < timings_.size() && i < profile_ms_.size(); ++i) {
    auto it = std::find_if(r.entries.begin(), r.entries.end(), [&](const auto& e) { return e.name == timings_[i].name; });
    if (it == r.entries.end()) r.entries.push_back({timings_[i].name, profile_ms_[i], 0.0});
    else it->ms_per_run += profile_ms_[i];
  }
  std::sort(r.entries.begin(), r.entries.end(), [](const auto& a, const auto& b) { return a.ms_per_run > b.ms_per_run; });
  double total = 0;
  for (const auto& e : r.entries) total += e.ms_per_run;
  for (auto& e : r.entries) {
    e.share = total > 0 ? e.ms_per_run / total : 0.0;
    e.ms_per_run /= double(profile_runs_);
  }
  r.ms_per_run = total / double(profile_runs_);
  return r;
}

void write_profile_report(const ProfileReport& r, std::FILE* out, size_t max_entries) {
  if (r.empty()) return;
  std::fprintf(out, "dispatch profile: %llu runs, %.1f ms of GPU time per run; by stage/kernel (ms per run):\n",
               static_cast<unsigned long long>(r.runs), r.ms_per_run);
  for (size_t i = 0; i < r.entries.size() && i < max_entries; ++i) {
    std::fprintf(out, "  %9.2f  %5.1f%%  %s\n", r.entries[i].ms_per_run, 100.0 * r.entries[i].share, r.entries[i].name.c_str());
  }
}

Graph::~Graph() {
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
