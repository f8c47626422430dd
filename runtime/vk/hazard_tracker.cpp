#include "embodied/vk/hazard_tracker.h"

namespace ep::vk {
namespace {

bool any_overlap(std::span<const BufferRange> a, std::span<const BufferRange> b) {
  for (const BufferRange& x : a) {
    for (const BufferRange& y : b) {
      if (x.overlaps(y)) return true;
    }
  }
  return false;
}

}  // namespace

bool HazardTracker::conflicts(std::span<const BufferRange> reads, std::span<const BufferRange> writes) const {
  return any_overlap(reads, pending_writes_) || any_overlap(writes, pending_writes_) ||
         any_overlap(writes, pending_reads_);
}

bool HazardTracker::access(std::span<const BufferRange> reads, std::span<const BufferRange> writes) {
  const bool hazard = conflicts(reads, writes);
  if (hazard) barrier();
  pending_reads_.insert(pending_reads_.end(), reads.begin(), reads.end());
  pending_writes_.insert(pending_writes_.end(), writes.begin(), writes.end());
  return hazard;
}

void HazardTracker::barrier() {
  pending_reads_.clear();
  pending_writes_.clear();
}

}  // namespace ep::vk
