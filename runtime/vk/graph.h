// Graph: a fixed sequence of GPU commands, planned and recorded once, re-submitted per frame.
//
// Build phase (GraphBuilder): declare tensors (name, bytes, memory category) and commands
// (dispatches, indirect dispatches, copies, fills) grouped into segments (one command buffer
// each) and timed stages. build() then, once (graph_memory.cpp, graph_descriptors.cpp,
// graph_record.cpp with hazard_tracker.h):
//   1. computes each activation tensor's lifetime and places activations in one shared arena
//      with the greedy-by-size planner; weights, state and staging are packed as they come;
//   2. allocates one VkDeviceMemory + VkBuffer per block (a category takes several blocks only
//      where maxMemoryAllocationSize forces it) and uploads initial data;
//   3. creates one descriptor set per dispatch, checking every binding against the device's
//      maxStorageBufferRange and offset alignment and every kernel against its reflected layout;
//   4. records every segment, inserting a memory barrier only where a command touches memory
//      that an earlier command since the last barrier wrote (or, for writes, read).
// Run phase (Graph): run(segment) submits the recorded buffer and waits with a timeout; per
// frame values reach shaders through host-visible staging tensors (a small uniform buffer or
// counters written by earlier dispatches, read with dispatch_indirect). No allocation happens
// after build(); see Context::seal().
//
// Activation lifetimes span the declaration order of all segments: segments that share an
// activation must run in that order each frame. Anything that must survive between frames
// belongs in kState.
#pragma once

#include <vulkan/vulkan.h>

#include <cstdint>
#include <cstdio>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/vk/context.h"
#include "embodied/vk/kernel_cache.h"

namespace ep::vk {

enum class MemoryCategory : uint8_t { kWeights = 0, kActivations, kState, kStaging, kCount };
constexpr int kCategoryCount = static_cast<int>(MemoryCategory::kCount);
const char* category_name(MemoryCategory c);

using TensorId = uint32_t;
constexpr TensorId kNoTensor = ~0u;
constexpr uint64_t kWholeTensor = ~0ull;

enum class Access : uint8_t { kRead = 1, kWrite = 2, kReadWrite = 3 };

// One descriptor binding: a byte range of a tensor.
struct Arg {
  TensorId tensor = kNoTensor;
  Access access = Access::kRead;
  uint64_t offset = 0;
  uint64_t range = kWholeTensor;
};

// A position in a tensor: ops read and write views, so callers can place an op's output inside
// a larger tensor (a slot of a window, a guarded test buffer, a concatenation).
struct View {
  TensorId tensor = kNoTensor;
  uint64_t offset = 0;  // bytes
  View() = default;
  View(TensorId t, uint64_t byte_offset = 0) : tensor(t), offset(byte_offset) {}
  bool valid() const { return tensor != kNoTensor; }
  View at(uint64_t extra_bytes) const { return View(tensor, offset + extra_bytes); }
};
inline Arg in(View v, uint64_t range) { return {v.tensor, Access::kRead, v.offset, range}; }
inline Arg out(View v, uint64_t range) { return {v.tensor, Access::kWrite, v.offset, range}; }
inline Arg inout(View v, uint64_t range) { return {v.tensor, Access::kReadWrite, v.offset, range}; }

struct Groups {
  uint32_t x = 1, y = 1, z = 1;
};
inline uint32_t div_up(uint64_t n, uint64_t d) { return static_cast<uint32_t>((n + d - 1) / d); }

struct StageTiming {
  std::string name;
  uint32_t segment = 0;
  double gpu_ms = 0;  // from timestamps; 0 when the device has none
};

// Per-dispatch GPU time of a graph built with ContextOptions::profile_dispatches: one entry per
// "<stage>/<kernel>" name, summed over the graph's runs, largest first. Empty when profiling is off
// or nothing ran yet.
struct ProfileReport {
  struct Entry {
    std::string name;
    double ms_per_run = 0;
    double share = 0;  // of the total, 0..1
  };
  uint64_t runs = 0;  // segment runs that were timed
  double ms_per_run = 0;
  std::vector<Entry> entries;
  bool empty() const { return entries.empty(); }
};

// Writes `r` as a small table (at most `max_entries` rows); nothing when it is empty.
void write_profile_report(const ProfileReport& r, std::FILE* out, size_t max_entries = 60);

struct Footprint {
  uint64_t bytes[kCategoryCount] = {};
  uint32_t blocks[kCategoryCount] = {};
  uint64_t activations_unplanned_bytes = 0;  // sum of activation sizes without aliasing
  uint32_t tensors = 0, dispatches = 0, barriers = 0, descriptor_sets = 0;
  uint32_t texel_views = 0;  // texel-buffer views, one per distinct (tensor range) bound as texels
  // Host bytes that build() produced initial data into (one buffer, freed once uploaded): the
  // largest piece of any produced tensor (GraphBuilder::PieceProducer), not counted in total().
  uint64_t init_staging_host_bytes = 0;
  uint64_t total() const {
    uint64_t t = 0;
    for (uint64_t b : bytes) t += b;
    return t;
  }
};

// What build() would allocate, computed without allocating (GraphBuilder::plan()): a dry run
// for models larger than the device, and the footprint report.
struct PlannedBlock {
  MemoryCategory category = MemoryCategory::kActivations;
  uint64_t bytes = 0;
  uint32_t tensors = 0;
};
struct MemoryPlan {
  Footprint footprint;               // bytes, blocks, tensors, dispatches, descriptor sets (no barriers)
  std::vector<PlannedBlock> blocks;  // in allocation order
  uint64_t largest_tensor[kCategoryCount] = {};
  uint64_t largest_binding = 0;      // bytes of the largest storage binding of any dispatch
  uint64_t bindings = 0;             // descriptor bindings over all dispatches
  uint64_t max_allocation_bytes = 0, max_binding_bytes = 0;  // the limits planned against
};

class Graph;

class GraphBuilder {
 public:
  GraphBuilder(Context& ctx, KernelCache& kernels);

  // `init` (optional) must stay valid until build(); without it, tensors start zeroed.
  TensorId tensor(std::string_view name, uint64_t bytes, MemoryCategory category, const void* init = nullptr);
  // Initial data made when build() uploads it, piece by piece: `produce(offset, bytes)` fills
  // the tensor's bytes [offset, offset + bytes.size()). Pieces come in order, each a whole number
  // of `unit` bytes (the last may be shorter) and at most max(unit, upload window) bytes, all
  // into one host buffer that build() frees once every tensor is uploaded: a model's packed
  // weights never sit on the host whole, not even one layer's (Footprint::init_staging_host_bytes
  // reports that buffer). Tensors are produced in declaration order. `unit` 0 = the whole tensor.
  using PieceProducer = std::function<Status(uint64_t offset, std::span<uint8_t> bytes)>;
  TensorId tensor(std::string_view name, uint64_t bytes, MemoryCategory category, uint64_t unit, PieceProducer produce);
  // The host-visible window initial data and upload()/download() go through (default 8 MiB, or
  // the largest initial data when smaller); tests shrink it to make pieces at small shapes.
  void set_upload_window_bytes(uint64_t bytes) { upload_window_bytes_ = bytes; }
  uint64_t tensor_bytes(TensorId t) const { return tensors_[t].bytes; }
  const std::string& tensor_name(TensorId t) const { return tensors_[t].name; }
  MemoryCategory tensor_category(TensorId t) const { return tensors_[t].category; }

  // Starts a new command buffer; commands go to the last one begun (segment 0 exists).
  uint32_t begin_segment(std::string_view name);
  // Starts a timed stage in the current segment.
  void begin_stage(std::string_view name);

  Status dispatch(std::string_view shader, const SpecConstants& spec, std::span<const Arg> args,
                  const void* push, uint32_t push_bytes, Groups groups);
  // Group counts read at run time from `counts` (3 x uint32 at `offset`), written by an earlier
  // command or by the host.
  Status dispatch_indirect(std::string_view shader, const SpecConstants& spec, std::span<const Arg> args,
                           const void* push, uint32_t push_bytes, TensorId counts, uint64_t offset);
  void copy(TensorId src, uint64_t src_offset, TensorId dst, uint64_t dst_offset, uint64_t bytes);
  void fill(TensorId dst, uint64_t offset, uint64_t bytes, uint32_t value);

  const Context& context() const { return ctx_; }
  Status status() const { return deferred_; }  // first error of a void method (copy/fill)

  // Plans, allocates and records. The builder must not be reused afterwards.
  Expected<std::unique_ptr<Graph>> build();
  // Plans as build() does (placement, every limit check) but allocates and records nothing;
  // initial data is not read. The builder must not be reused afterwards.
  Expected<MemoryPlan> plan();

 private:
  friend class Graph;
  struct TensorInfo {
    std::string name;
    uint64_t bytes = 0;
    MemoryCategory category = MemoryCategory::kActivations;
    const void* init = nullptr;
    PieceProducer produce;
    uint64_t unit = 0;
    int first_use = -1, last_use = -1;
    uint32_t block = 0;
    uint64_t offset = 0;
  };
  enum class Kind : uint8_t { kDispatch, kDispatchIndirect, kCopy, kFill };
  struct Command {
    Kind kind = Kind::kDispatch;
    uint32_t segment = 0;
    int stage = -1;
    const Kernel* kernel = nullptr;
    uint32_t first_arg = 0, arg_count = 0;
    uint32_t push_offset = 0, push_bytes = 0;
    Groups groups;
    TensorId aux = kNoTensor;  // indirect counts, or copy source
    uint64_t aux_offset = 0;
    TensorId dst = kNoTensor;
    uint64_t dst_offset = 0, bytes = 0;
    uint32_t value = 0;
  };
  struct Stage {
    std::string name;
    uint32_t segment = 0;
  };
  // The parts of build(), in that order.
  // graph_memory.cpp: lifetimes and placement of every tensor into blocks (plan() too), the
  // blocks' buffers and memory, the initial data.
  Status place(std::vector<PlannedBlock>* blocks, uint64_t* activations_unplanned);
  Status allocate_blocks(Graph& graph);
  Status upload_initial_data(Graph& graph, uint64_t window_bytes);
  uint64_t window_bytes(bool count_planned_weights) const;
  // graph_descriptors.cpp: binding `b` of dispatch `c` against the device's range and
  // alignment limits; one descriptor set per dispatch (by command index).
  Status check_binding(const Command& c, uint32_t b, uint64_t* range) const;
  Status create_descriptor_sets(Graph& graph, std::vector<VkDescriptorSet>* sets);
  // graph_record.cpp: command pool, fence, command buffers (one per segment, then the transfer
  // buffer) and timestamp queries; every segment recorded, barriers where hazard_tracker.h says.
  Status create_command_objects(Graph& graph, bool timestamps, std::vector<VkCommandBuffer>* cmds);
  Status record_segments(Graph& graph, std::span<const VkCommandBuffer> cmds, std::span<const VkDescriptorSet> sets,
                         bool timestamps);
  Status add_dispatch(Kind kind, std::string_view shader, const SpecConstants& spec, std::span<const Arg> args,
                      const void* push, uint32_t push_bytes, Groups groups, TensorId counts, uint64_t offset);
  Status check_tensor(TensorId t, uint64_t offset, uint64_t bytes, const char* what) const;
  // copy() and fill(): a transfer into dst in the current segment and stage, recorded when
  // `checks` passed (else its error is kept for status() and build()).
  void add_transfer(Status checks, Kind kind, TensorId dst, uint64_t dst_offset, uint64_t bytes, TensorId src,
                    uint64_t src_offset, uint32_t value);

  Context& ctx_;
  KernelCache& kernels_;
  std::vector<TensorInfo> tensors_;
  std::vector<Command> commands_;
  std::vector<Arg> args_;
  std::vector<uint8_t> push_data_;
  std::vector<std::string> segments_;
  std::vector<Stage> stages_;
  uint32_t current_segment_ = 0;
  int current_stage_ = -1;
  Status deferred_;
  bool built_ = false;
  uint64_t upload_window_bytes_ = 8ull << 20;
  // ContextOptions::profile_dispatches: every dispatch gets its own timed stage,
  // "<stage>/<kernel>", and Graph::profile_report() sums their GPU time over the runs.
  bool profile_ = false;
  std::string parent_stage_;
};

class Graph {
 public:
  ~Graph();
  Graph(const Graph&) = delete;
  Graph& operator=(const Graph&) = delete;

  uint32_t segment_count() const { return static_cast<uint32_t>(segments_.size()); }
  // Submits segment `s` and waits for it. Timings of its stages are refreshed.
  Status run(uint32_t s);
  Status run_all();

  // Host access to host-visible tensors (staging, or any tensor on unified-memory devices).
  void* host_pointer(TensorId t) const;
  Status write(TensorId t, const void* data, uint64_t bytes, uint64_t offset = 0);
  Status read(TensorId t, void* data, uint64_t bytes, uint64_t offset = 0) const;
  // Copies through the upload window with a pre-allocated transfer command buffer; works for
  // device-local tensors too. For start-up and tests: it waits for the queue.
  Status upload(TensorId t, const void* data, uint64_t bytes, uint64_t offset = 0);
  Status download(TensorId t, void* data, uint64_t bytes, uint64_t offset = 0);

  uint64_t tensor_bytes(TensorId t) const { return tensors_[t].bytes; }
  const Footprint& footprint() const { return footprint_; }
  std::span<const StageTiming> timings() const { return timings_; }
  uint32_t barriers_in_segment(uint32_t s) const { return segments_[s].barriers; }
  // The GPU time per stage and kernel so far (ContextOptions::profile_dispatches); empty when off.
  ProfileReport profile_report() const;

 private:
  friend class GraphBuilder;
  explicit Graph(Context& ctx) : ctx_(ctx) {}
  struct Block {
    VkBuffer buffer = VK_NULL_HANDLE;
    VkDeviceMemory memory = VK_NULL_HANDLE;
    uint64_t bytes = 0;
    uint8_t* mapped = nullptr;
    MemoryCategory category = MemoryCategory::kActivations;
  };
  struct Segment {
    std::string name;
    VkCommandBuffer cmd = VK_NULL_HANDLE;
    uint32_t first_query = 0, query_count = 0;
    uint32_t barriers = 0;
  };
  Status transfer(TensorId t, void* host, uint64_t bytes, uint64_t offset, bool to_device);
  Status zero_blocks();

  Context& ctx_;
  std::vector<GraphBuilder::TensorInfo> tensors_;
  std::vector<Block> blocks_;
  std::vector<Segment> segments_;
  std::vector<StageTiming> timings_;
  std::vector<uint64_t> query_results_;
  VkCommandPool pool_ = VK_NULL_HANDLE;
  VkCommandBuffer transfer_cmd_ = VK_NULL_HANDLE;
  VkDescriptorPool descriptor_pool_ = VK_NULL_HANDLE;
  VkQueryPool query_pool_ = VK_NULL_HANDLE;
  VkFence fence_ = VK_NULL_HANDLE;
  std::vector<VkBufferView> buffer_views_;  // texel-buffer bindings
  TensorId upload_window_ = kNoTensor;
  Footprint footprint_;
  std::vector<double> profile_ms_;  // profile_dispatches: per stage, summed over runs
  uint64_t profile_runs_ = 0;
};

}  // namespace ep::vk
