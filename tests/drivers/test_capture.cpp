// The capture side of the loop: the bounded queue's drop-oldest and wait policies and their
// counts, the capture thread with a slow consumer, a live pose stream, and clean shutdown on
// SIGINT with outputs flushed (through the ep_capture_stub binary).
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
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
  std::this_thread::sleep_for(50ms);
  EXPECT_FALSE(third_pushed.load());  // full: the producer waits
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
}

TEST(FrameQueue, CloseWakesAWaitingProducerAndDrainsTheReader) {
  auto q = FrameQueue::create(1, kTiny, QueuePolicy::kWait);
  push(**q, 0);
  std::thread producer([&] { EXPECT_EQ((*q)->begin_write(), nullptr); });
  std::this_thread::sleep_for(20ms);
  (*q)->close();
  producer.join();
  Frame* f = (*q)->begin_read(0ms);
  ASSERT_NE(f, nullptr);  // what was ready is still delivered
  (*q)->end_read();
  EXPECT_EQ((*q)->begin_read(0ms), nullptr);
  EXPECT_FALSE(FrameQueue::create(0, kTiny, QueuePolicy::kWait).has_value());
}

// Consumes until the queue closes, sleeping `delay` per frame; returns the indices seen.
std::vector<uint64_t> slow_consumer(FrameQueue& q, std::chrono::milliseconds delay) {
  std::vector<uint64_t> seen;
  seen.reserve(1000);
  for (;;) {
    Frame* f = q.begin_read(200ms);
    if (!f) {
      if (q.closed()) break;
      continue;
    }
    seen.push_back(f->index);
    q.end_read();
    std::this_thread::sleep_for(delay);
  }
  return seen;
}

TEST(CaptureThread, LiveSourceWithSlowConsumerDropsOldestAndCountsAddUp) {
  auto src = make_frame_source("synthetic:?frames=60&width=32&height=24&live=1&fps=200");
  ASSERT_TRUE(src.has_value());
  ASSERT_TRUE((*src)->open(FrameCapacities{}).is_ok());
  auto q = FrameQueue::create(2, (*src)->info().capacities(), QueuePolicy::kDropOldest);
  CaptureThread capture(**src, **q, nullptr, CaptureOptions{});
  ASSERT_TRUE(capture.start().is_ok());
  const std::vector<uint64_t> seen = slow_consumer(**q, 20ms);  // 50 fps against 200 fps
  capture.join();
  const QueueStats s = (*q)->stats();
  EXPECT_EQ(capture.stats().frames, 60u);
  EXPECT_EQ(s.pushed, 60u);
  EXPECT_GT(s.dropped, 20u);
  EXPECT_EQ(s.popped + s.dropped, s.pushed);
  EXPECT_EQ(seen.size(), s.popped);
  for (size_t i = 1; i < seen.size(); ++i) EXPECT_LT(seen[i - 1], seen[i]);  // in order, gaps = drops
  ASSERT_FALSE(seen.empty());
  EXPECT_EQ(seen.back(), 59u);  // the freshest frame always reaches the consumer
  EXPECT_EQ(capture.end_status().code(), StatusCode::kUnavailable);  // the sequence ended
  std::printf("live 200 fps, consumer 50 fps: %llu pushed, %llu consumed, %llu dropped\n",
              (unsigned long long)s.pushed, (unsigned long long)s.popped, (unsigned long long)s.dropped);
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
  const std::vector<uint64_t> seen = slow_consumer(**q, 5ms);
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
  pid_t pid = 0;
  ASSERT_EQ(posix_spawn(&pid, EP_CAPTURE_STUB, nullptr, nullptr, argv, environ), 0);
  // Fully buffered output: wait until the child has run a while (the file exists), then signal.
  const auto t0 = std::chrono::steady_clock::now();
  while (!std::filesystem::exists(out) && std::chrono::steady_clock::now() - t0 < 10s) std::this_thread::sleep_for(10ms);
  std::this_thread::sleep_for(300ms);
  ASSERT_EQ(::kill(pid, SIGINT), 0);
  int status = 0;
  pid_t done = 0;
  const auto t1 = std::chrono::steady_clock::now();
  while ((done = ::waitpid(pid, &status, WNOHANG)) == 0 && std::chrono::steady_clock::now() - t1 < 5s)
    std::this_thread::sleep_for(10ms);
  if (done == 0) {
    ::kill(pid, SIGKILL);
    ::waitpid(pid, &status, 0);
    FAIL() << "the loop did not stop within 5 s of SIGINT";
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
  EXPECT_GT(frames, 5u);
  std::ostringstream want;
  want << "end frames=" << frames << " ";
  EXPECT_EQ(last.rfind(want.str(), 0), 0u) << last;
  EXPECT_NE(last.find("signal=2"), std::string::npos) << last;
}

}  // namespace
}  // namespace ep::drivers
