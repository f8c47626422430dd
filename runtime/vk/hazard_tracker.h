// Which recorded command must wait for which. A graph records its commands in order and puts a
// memory barrier before a command only where the command's accesses conflict with those made
// since the last barrier: it reads a range written since (read-after-write), or writes a range
// read since (write-after-read) or written since (write-after-write). Reads after reads never
// wait. Plain byte ranges of memory blocks, no Vulkan: the graph maps its tensors to ranges and
// records the barriers this decides.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

namespace ep::vk {

// Bytes [begin, end) of one memory block.
struct BufferRange {
  uint32_t block = 0;
  uint64_t begin = 0, end = 0;
  bool overlaps(const BufferRange& o) const { return block == o.block && begin < o.end && o.begin < end; }
};

class HazardTracker {
 public:
  // The next command's accesses. Returns true when a barrier must precede the command; the
  // accesses before that barrier are then forgotten. Either way the command's own are kept.
  bool access(std::span<const BufferRange> reads, std::span<const BufferRange> writes);
  // Whether the accesses would conflict with those since the last barrier (nothing is kept).
  bool conflicts(std::span<const BufferRange> reads, std::span<const BufferRange> writes) const;
  // A barrier recorded for another reason (the start of a command buffer): nothing is pending.
  void barrier();

 private:
  std::vector<BufferRange> pending_reads_, pending_writes_;
};

}  // namespace ep::vk
