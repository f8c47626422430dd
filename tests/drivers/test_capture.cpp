// The capture side of the loop: the bounded queue's drop-oldest and wait policies and their
// counts, the capture thread with a slow consumer, a live pose stream, and clean shutdown on
// SIGINT with outputs flushed (through the ep_capture_stub binary). No test sleeps and then
// checks: each waits for what the code under test reports (queue counters, a gated source, the
// stub's "running" line).
#include <gtest/gtest.h>

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>
#include <vector>

#include "embodied/drivers/capture/capture_thread.h"
#include "embodied/drivers/capture/frame_queue.h"
#include "embodied/core/alloc_stats.h"
#include "drivers_test_support.h"
#include "embodied/drivers/pose/tum_stream_pose_source.h"
#include "embodied/drivers/source_factory.h"

extern char** environ;

namespace ep::drivers {
namespace {

using namespace std::chrono_literals;
const FrameCapacities kTiny{16, 16, 16, 16, 0};

void push(FrameQueue& q, uint64_t index) {
  Frame* f = q.begin_write();
  ASSERT_NE(f, nullptr);
  f->index = index;
  q.commit_write();
}

TEST(FrameQueue, DropOldestKeepsTheNewestFramesAndCountsTheDrops) {
  auto q = FrameQueue::create(3, kTiny, QueuePolicy::kDropOldest);
  ASSERT_TRUE(q.has_value());
  alloc::register_project_thread();
  const alloc::Counts before = alloc::snapshot();
  for (uint64_t i = 0; i < 10; ++i) push(**q, i);  // nobody reads
  const alloc::Counts used = alloc::difference(alloc::snapshot(), before);
  EXPECT_EQ((*q)->stats().dropped, 7u);
  EXPECT_EQ((*q)->stats().pushed, 10u);
  for (uint64_t want : {7u, 8u, 9u}) {
    Frame* f = (*q)->begin_read(0ms);
    ASSERT_NE(f, nullptr);
    EXPECT_EQ(f->index, want);
    (*q)->end_read();
  }
  EXPECT_EQ((*q)->begin_read(1ms), nullptr);
  EXPECT_EQ((*q)->stats().popped, 3u);
  if (alloc::hooks_installed()) {
    EXPECT_EQ(used.project(), 0u);
  }
}

TEST(FrameQueue, WaitPolicyNeverDropsAndBlocksTheProducer) {
  auto q = FrameQueue::create(2, kTiny, QueuePolicy::kWait);
  ASSERT_TRUE(q.has_value());
  push(**q, 0);
  push(**q, 1);
  std::atomic<bool> third_pushed{false};
  std::thread producer([&] {
    push(**q, 2);
    third_pushed = true;
  });
  // The producer is inside begin_write, waiting for a slot: nothing can free one but this thread.
  EXPECT_TRUE(test::eventually([&] { return (*q)->stats().producer_waits == 1; }));
  EXPECT_FALSE(third_pushed.load());
  Frame* f = (*q)->begin_read(0ms);
  ASSERT_NE(f, nullptr);
  EXPECT_EQ(f->index, 0u);
  (*q)->end_read();
  producer.join();
  EXPECT_TRUE(third_pushed.load());
  for (uint64_t want : {1u, 2u}) {
    f = (*q)->begin_read(100ms);
    ASSERT_NE(f, nullptr);
    EXPECT_EQ(f->index, want);
    (*q)->end_read();
  }
  EXPECT_EQ((*q)->stats().dropped, 0u);
  EXPECT_EQ((*q)->stats().producer_waits, 1u);
}

TEST(FrameQueue, CloseWakesAWaitingProducerAndDrainsTheReader) {
  auto q = FrameQueue::create(1, kTiny, QueuePolicy::kWait);
  push(**q, 0);
  std::thread producer([&] { EXPECT_EQ((*q)->begin_write(), nullptr); });
  ASSERT_TRUE(test::eventually([&] { return (*q)->stats().producer_waits == 1; }));  // it waits for a slot
  (*q)->close();
  producer.join();
  Frame* f = (*q)->begin_read(0ms);
  ASSERT_NE(f, nullptr);  // what was ready is still delivered
  (*q)->end_read();
  EXPECT_EQ((*q)->begin_read(0ms), nullptr);
  EXPECT_FALSE(FrameQueue::create(0, kTiny, QueuePolicy::kWait).has_value());
}

// A live camera whose frames come only when the test lets them: next() delivers one frame per
// release() and says when the capture thread is back asking for the next one, i.e. when every
// frame delivered so far has been committed to the queue. The frame clock is the test's.
class GatedLiveSource final : public FrameSource {
 public:
  explicit GatedLiveSource(uint64_t frames) {
    info_.uri = info_.kind = "gated";
    info_.live = true;
    info_.frame_count = int64_t(frames);  // a finite live sequence: its end is kUnavailable
    info_.colour_width = info_.colour_height = 16;
  }
  Status open(const FrameCapacities&) override { return Status::ok(); }
  Status next(Frame& frame, std::chrono::milliseconds timeout) override {
    std::unique_lock<std::mutex> lock(mutex_);
    if (delivered_ == uint64_t(info_.frame_count)) return Status(StatusCode::kUnavailable, "the sequence ended");
    asking_ = true;
    changed_.notify_all();
    const bool released = changed_.wait_for(lock, timeout, [&] { return permits_ > 0; });
    asking_ = false;
    if (!released) return Status(StatusCode::kTimeout, "no frame released");
    --permits_;
    frame.index = delivered_++;
    return Status::ok();
  }
  const SourceInfo& info() const override { return info_; }
  void close() override {}

  // Lets `n` more frames through and waits until the capture thread has committed them all.
  bool release_and_wait(uint64_t n) {
    std::unique_lock<std::mutex> lock(mutex_);
    const uint64_t want = delivered_ + n;
    permits_ += n;
    changed_.notify_all();
    const bool last = want == uint64_t(info_.frame_count);  // after the last, next() is not waited in
    return changed_.wait_for(lock, 10s, [&] { return delivered_ == want && (asking_ || last); });
  }

 private:
  SourceInfo info_;
  std::mutex mutex_;
  std::condition_variable changed_;
  uint64_t permits_ = 0, delivered_ = 0;
  bool asking_ = false;
};

// Every frame that is ready now, oldest first.
std::vector<uint64_t> drain(FrameQueue& q) {
  std::vector<uint64_t> seen;
  while (Frame* f = q.begin_read(0ms)) {
    seen.push_back(f->index);
    q.end_read();
  }
  return seen;
}

TEST(CaptureThread, LiveSourceWithSlowConsumerDropsOldestAndCountsAddUp) {
  GatedLiveSource src(60);
  auto q = FrameQueue::create(2, kTiny, QueuePolicy::kDropOldest);
  CaptureThread capture(src, **q, nullptr, CaptureOptions{});
  ASSERT_TRUE(capture.start().is_ok());
  // The consumer is slower than the camera: 10 frames arrive before it reads, then 5, then the
  // rest. Two ready slots keep the two newest each time.
  ASSERT_TRUE(src.release_and_wait(10));
  std::vector<uint64_t> seen = drain(**q);
  EXPECT_EQ(seen, (std::vector<uint64_t>{8, 9}));
  ASSERT_TRUE(src.release_and_wait(5));
  Frame* f = (*q)->begin_read(0ms);
  ASSERT_NE(f, nullptr);
  EXPECT_EQ(f->index, 13u);
  (*q)->end_read();
  ASSERT_TRUE(src.release_and_wait(45));
  capture.join();  // the sequence ended: the queue is closed
  seen = drain(**q);
  EXPECT_EQ(seen, (std::vector<uint64_t>{58, 59}));  // the freshest frames reach the consumer
  const QueueStats s = (*q)->stats();
  EXPECT_EQ(capture.stats().frames, 60u);
  EXPECT_EQ(s.pushed, 60u);
  EXPECT_EQ(s.popped, 5u);
  EXPECT_EQ(s.dropped, 55u);  // 8, then 3, then 14 and 15..57
  EXPECT_EQ(capture.end_status().code(), StatusCode::kUnavailable);  // the sequence ended
}

TEST(CaptureThread, RecordedSourceNeverDropsAndHonoursEveryAndMaxFrames) {
  auto src = make_frame_source("synthetic:?frames=30&width=32&height=24");
  ASSERT_TRUE((*src)->open(FrameCapacities{}).is_ok());
  auto q = FrameQueue::create(2, (*src)->info().capacities(), QueuePolicy::kWait);
  CaptureOptions o;
  o.every = 3;
  o.max_frames = 8;
  CaptureThread capture(**src, **q, nullptr, o);
  ASSERT_TRUE(capture.start().is_ok());
  // A consumer slower than the source: the producer fills both slots and waits.
  ASSERT_TRUE(test::eventually([&] { return (*q)->stats().producer_waits >= 1; }));
  std::vector<uint64_t> seen;
  for (;;) {
    Frame* f = (*q)->begin_read(200ms);
    if (!f) {
      if ((*q)->closed()) break;
      continue;
    }
    seen.push_back(f->index);
    (*q)->end_read();
  }
  capture.join();
  EXPECT_EQ((*q)->stats().dropped, 0u);
  ASSERT_EQ(seen.size(), 8u);
  for (size_t i = 0; i < seen.size(); ++i) EXPECT_EQ(seen[i], 3 * i);
  EXPECT_TRUE(capture.end_status().is_ok());
}

TEST(TumStream, PosesFromAPipeAreInterpolatedAndBadLinesSkipped) {
  test::TempDir t("pose_fifo");
  const std::string fifo = t / "odometry";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  auto p = make_pose_source("tum:" + fifo);
  ASSERT_TRUE(p.has_value()) << p.status().message();
  ASSERT_TRUE((*p)->open().is_ok());
  const int w = ::open(fifo.c_str(), O_WRONLY);
  ASSERT_GE(w, 0);
  const std::string lines = "0.0 0 0 0 0 0 0 1\nnot a pose\n1.0 2 0 0 0 0 0 1\n";
  ASSERT_EQ(::write(w, lines.data(), lines.size()), ssize_t(lines.size()));
  auto mid = (*p)->pose_at(0.25, 0, 1000ms);
  ASSERT_TRUE(mid.has_value()) << mid.status().message();
  EXPECT_NEAR(mid->cam2global(0, 3), 0.5, 1e-12);
  // A frame newer than the newest pose waits, then times out.
  EXPECT_EQ((*p)->pose_at(1.5, 1, 50ms).status().code(), StatusCode::kTimeout);
  const std::string later = "2.0 4 0 0 0 0 0 1\n";
  ASSERT_EQ(::write(w, later.data(), later.size()), ssize_t(later.size()));
  auto after = (*p)->pose_at(1.5, 1, 1000ms);
  ASSERT_TRUE(after.has_value()) << after.status().message();
  EXPECT_NEAR(after->cam2global(0, 3), 3.0, 1e-12);
  ::close(w);
  auto* stream = dynamic_cast<TumStreamPoseSource*>(p->get());
  ASSERT_NE(stream, nullptr);
  EXPECT_EQ(stream->lines_accepted(), 3u);
  EXPECT_EQ(stream->lines_rejected(), 1u);
}

TEST(PoseSource, AppliedPosesAreValidatedPerFrame) {
  test::TempDir t("pose_matrices");
  test::write_file(t / "poses.txt", "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n2 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  auto p = make_pose_source("matrices:" + t / "poses.txt");
  ASSERT_TRUE(p.has_value());
  ASSERT_TRUE((*p)->open().is_ok());
  auto f = Frame::allocate(kTiny);
  f->index = 0;
  apply_pose_source(**p, *f, 0ms);
  EXPECT_EQ(f->pose, PoseState::kMeasured);
  f->index = 1;
  apply_pose_source(**p, *f, 0ms);
  EXPECT_EQ(f->pose, PoseState::kRejected);
  EXPECT_NE(std::string(f->pose_status.message()).find("not orthonormal"), std::string::npos) << f->pose_status.message();
  f->index = 2;
  apply_pose_source(**p, *f, 0ms);
  EXPECT_EQ(f->pose, PoseState::kNone);
}

// Clean shutdown: the stub loop is signalled mid-stream and must exit 0 with every line flushed.
TEST(Shutdown, SigintStopsTheLoopAndFlushesOutputs) {
  test::TempDir t("shutdown");
  const std::string out = t / "lines.txt";
  std::string uri = "synthetic:?frames=100000&width=32&height=24&live=1&fps=100";
  char* argv[] = {const_cast<char*>(EP_CAPTURE_STUB), const_cast<char*>(out.c_str()), uri.data(), nullptr};
  // The stub says "running" on stderr once its handlers are installed and 10 frames are through.
  int pipe_fds[2];
  ASSERT_EQ(::pipe(pipe_fds), 0);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, pipe_fds[1], STDERR_FILENO);
  posix_spawn_file_actions_addclose(&actions, pipe_fds[0]);
  pid_t pid = 0;
  const int spawned = posix_spawn(&pid, EP_CAPTURE_STUB, &actions, nullptr, argv, environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(pipe_fds[1]);
  ASSERT_EQ(spawned, 0);
  std::string said;
  pollfd p{pipe_fds[0], POLLIN, 0};
  while (said.find("running\n") == std::string::npos && ::poll(&p, 1, 30000) == 1) {
    char buf[256];
    const ssize_t n = ::read(pipe_fds[0], buf, sizeof buf);
    if (n <= 0) break;
    said.append(buf, size_t(n));
  }
  ::close(pipe_fds[0]);
  if (said.find("running\n") == std::string::npos) {
    ::kill(pid, SIGKILL);
    ::waitpid(pid, nullptr, 0);
    FAIL() << "the stub never said it was running: " << said;
  }
  ASSERT_EQ(::kill(pid, SIGINT), 0);
  int status = 0;
  pid_t done = 0;
  test::eventually([&] { return (done = ::waitpid(pid, &status, WNOHANG)) != 0; }, 30s);
  if (done == 0) {
    ::kill(pid, SIGKILL);
    ::waitpid(pid, &status, 0);
    FAIL() << "the loop did not stop within 30 s of SIGINT";
  }
  ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << WTERMSIG(status);
  EXPECT_EQ(WEXITSTATUS(status), 0);
  std::ifstream f(out);
  std::string line, last;
  uint64_t frames = 0;
  while (std::getline(f, line)) {
    if (line.rfind("frame ", 0) == 0) ++frames;
    last = line;
  }
  EXPECT_GE(frames, 10u);
  std::ostringstream want;
  want << "end frames=" << frames << " ";
  EXPECT_EQ(last.rfind(want.str(), 0), 0u) << last;
  EXPECT_NE(last.find("signal=2"), std::string::npos) << last;
}

}  // namespace
}  // namespace ep::drivers
