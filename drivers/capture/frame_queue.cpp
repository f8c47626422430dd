#include "embodied/drivers/capture/frame_queue.h"

namespace ep::drivers {

Expected<std::unique_ptr<FrameQueue>> FrameQueue::create(size_t capacity, const FrameCapacities& caps,
                                                         QueuePolicy policy) {
  if (capacity == 0 || capacity > 1024)
    return Status::error(StatusCode::kInvalidArgument, "frame queue capacity %zu outside 1..1024", capacity);
  std::unique_ptr<FrameQueue> q(new FrameQueue());
  q->capacity_ = capacity;
  q->policy_ = policy;
  const size_t slots = capacity + 2;
  q->slots_.reserve(slots);
  q->free_.reserve(slots);
  for (size_t i = 0; i < slots; ++i) {
    EP_ASSIGN_OR_RETURN(Frame f, Frame::allocate(caps));
    q->slots_.push_back(std::move(f));
    q->free_.push_back(slots - 1 - i);
  }
  q->ready_.assign(capacity, 0);
  return q;
}

Frame* FrameQueue::begin_write() {
  std::unique_lock<std::mutex> lock(mutex_);
  if (writing_ != SIZE_MAX) return nullptr;  // one write at a time
  for (bool waited = false;; waited = true) {
    if (closed_) return nullptr;
    // kWait holds the producer while the ready slots are full; kDropOldest always has a free
    // slot (capacity + 2 slots, one writer, one reader) and drops at commit instead.
    if (!free_.empty() && (policy_ == QueuePolicy::kDropOldest || ready_count_ < capacity_)) break;
    if (!waited) ++stats_.producer_waits;
    space_.wait(lock);
  }
  writing_ = free_.back();
  free_.pop_back();
  return &slots_[writing_];
}

void FrameQueue::commit_write() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (writing_ == SIZE_MAX) return;
  if (ready_count_ == capacity_) {  // only under kDropOldest: the oldest unread frame goes
    free_.push_back(ready_[ready_head_]);
    ready_head_ = (ready_head_ + 1) % capacity_;
    --ready_count_;
    ++stats_.dropped;
  }
  ready_[(ready_head_ + ready_count_) % capacity_] = writing_;
  ++ready_count_;
  writing_ = SIZE_MAX;
  ++stats_.pushed;
  if (ready_count_ > stats_.max_ready) stats_.max_ready = ready_count_;
  data_.notify_one();
}

void FrameQueue::abort_write() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (writing_ == SIZE_MAX) return;
  free_.push_back(writing_);
  writing_ = SIZE_MAX;
}

Frame* FrameQueue::begin_read(std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (reading_ != SIZE_MAX) return nullptr;
  if (!data_.wait_for(lock, timeout, [this] { return ready_count_ > 0 || closed_; })) return nullptr;
  if (ready_count_ == 0) return nullptr;  // closed and drained
  reading_ = ready_[ready_head_];
  ready_head_ = (ready_head_ + 1) % capacity_;
  --ready_count_;
  ++stats_.popped;
  return &slots_[reading_];
}

void FrameQueue::end_read() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (reading_ == SIZE_MAX) return;
  free_.push_back(reading_);
  reading_ = SIZE_MAX;
  space_.notify_one();
}

void FrameQueue::close() {
  std::lock_guard<std::mutex> lock(mutex_);
  closed_ = true;
  space_.notify_all();
  data_.notify_all();
}

bool FrameQueue::closed() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return closed_;
}

QueueStats FrameQueue::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

}  // namespace ep::drivers
