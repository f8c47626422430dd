// FrameQueue: the bounded hand-over between the capture thread and the consumer (inference).
//
// It owns capacity + 2 Frames allocated at create() (one being written, one being read, up to
// `capacity` ready) and passes them by slot, never copying pixels and never allocating after
// create(). When the ready slots are full:
//   kDropOldest (live cameras): the producer takes back the oldest unread frame (counted as a
//     drop) so the consumer always gets the freshest frames;
//   kWait (recordings, synthetic): the producer waits until the consumer frees a slot.
// Thread-safety: one producer thread and one consumer thread.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/drivers/frame.h"

namespace ep::drivers {

enum class QueuePolicy : uint8_t { kDropOldest, kWait };

struct QueueStats {
  uint64_t pushed = 0;     // frames committed by the producer
  uint64_t popped = 0;     // frames handed to the consumer
  uint64_t dropped = 0;    // ready frames discarded unread (kDropOldest only)
  size_t max_ready = 0;    // high-water mark of ready frames
  uint64_t producer_waits = 0;  // writes that found the ready slots full and waited (kWait only)
};

class FrameQueue {
 public:
  static Expected<std::unique_ptr<FrameQueue>> create(size_t capacity, const FrameCapacities& frame_capacities,
                                                      QueuePolicy policy);

  // Producer. begin_write() returns a slot to fill (waiting under kWait while full), or null
  // once the queue is closed. Then exactly one of commit_write() / abort_write().
  Frame* begin_write();
  void commit_write();
  void abort_write();

  // Consumer. begin_read() returns the oldest ready frame, or null on timeout or when the
  // queue is closed and drained. Then end_read() to give the slot back.
  Frame* begin_read(std::chrono::milliseconds timeout);
  void end_read();

  // No more writes; readers still drain what is ready. Wakes every waiter.
  void close();
  bool closed() const;

  QueueStats stats() const;
  QueuePolicy policy() const { return policy_; }
  size_t capacity() const { return capacity_; }

 private:
  FrameQueue() = default;
  size_t capacity_ = 0;
  QueuePolicy policy_ = QueuePolicy::kWait;
  std::vector<Frame> slots_;
  std::vector<size_t> free_;   // stack of free slot indices (capacity fixed at create)
  std::vector<size_t> ready_;  // FIFO ring of ready slot indices
  size_t ready_head_ = 0, ready_count_ = 0;
  size_t writing_ = SIZE_MAX, reading_ = SIZE_MAX;
  bool closed_ = false;
  QueueStats stats_;
  mutable std::mutex mutex_;
  std::condition_variable space_, data_;
};

}  // namespace ep::drivers
