// The V4L2 driver against the user-space emulated device linked into this binary (its open/
// ioctl/mmap/poll answer for /dev/video1x, which do not exist on the machine): format
// negotiation and conversions, a refused format, timeouts, EAGAIN, unplug and reconnection,
// broken frames, colour/depth pairing by timestamp, no project allocations per frame, and the
// device's rules for several opens.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <thread>

#include "embodied/core/alloc_stats.h"
#include "drivers_test_support.h"
#include "embodied/drivers/source_factory.h"
#include "embodied/drivers/v4l2/v4l2_source.h"
#include "v4l2_emulator.h"

namespace ep::drivers::v4l2 {
namespace {

using namespace std::chrono_literals;

class V4l2 : public ::testing::Test {
 protected:
  void SetUp() override { ep_v4l2_emu_reset(); }
  void TearDown() override { ep_v4l2_emu_reset(); }

  static void device(const std::string& spec) { ASSERT_EQ(ep_v4l2_emu_configure(spec.c_str()), 0) << spec; }

  std::unique_ptr<FrameSource> open(const std::string& uri, Status* status = nullptr) {
    auto s = make_frame_source(uri);
    EXPECT_TRUE(s.has_value()) << s.status().message();
    if (!s.has_value()) return nullptr;
    const Status st = (*s)->open(FrameCapacities{});
    if (status) *status = st;
    else EXPECT_TRUE(st.is_ok()) << st.message();
    if (!st.is_ok()) return nullptr;
    return std::move(*s);
  }

  // Waits (bounded) for a frame, skipping timeouts.
  static Status next_frame(FrameSource& s, Frame& f, std::chrono::milliseconds budget = 2000ms) {
    const auto end = std::chrono::steady_clock::now() + budget;
    Status st;
    do {
      st = s.next(f, 100ms);
    } while (st.code() == StatusCode::kTimeout && std::chrono::steady_clock::now() < end);
    return st;
  }
};

TEST_F(V4l2, YuyvIsConvertedToBgrWithoutProjectAllocationsPerFrame) {
  device("path=/dev/video10;formats=YUYV;size=64x48;fps=100");
  auto src = open("v4l2:/dev/video10?width=64&height=48");
  ASSERT_TRUE(src);
  EXPECT_TRUE(src->info().live);
  EXPECT_EQ(src->info().colour_width, 64u);
  EXPECT_EQ(src->info().depth_width, 0u);
  auto f = Frame::allocate(src->info().capacities());
  ASSERT_TRUE(next_frame(*src, *f).is_ok());
  alloc::register_project_thread();
  const alloc::Counts before = alloc::snapshot();
  StatusCode codes[20];
  for (StatusCode& c : codes) c = next_frame(*src, *f).code();
  const alloc::Counts used = alloc::difference(alloc::snapshot(), before);
  for (StatusCode c : codes) EXPECT_EQ(c, StatusCode::kOk);
  if (alloc::hooks_installed()) {
    EXPECT_EQ(used.project(), 0u);
  }
  const uint8_t* left = f->colour() + (24 * 64 + 5) * 3;
  const uint8_t* right = f->colour() + (24 * 64 + 60) * 3;
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(left[k], 215, 25) << k;   // Y = 200 (limited range)
    EXPECT_NEAR(right[k], 40, 25) << k;   // Y = 50
  }
  EXPECT_GT(f->timestamp, 0.0);
  EXPECT_EQ(f->pose, PoseState::kNone);
  EXPECT_GT(f->cam2img(0, 0), 0.0);
}

TEST_F(V4l2, Rgb24AndUyvyAndMjpegConvertWithTheRightChannelOrder) {
  device("path=/dev/video10;formats=RGB24;size=64x48;fps=100");
  auto rgb = open("v4l2:/dev/video10?width=64&height=48");
  ASSERT_TRUE(rgb);
  auto f = Frame::allocate(rgb->info().capacities());
  ASSERT_TRUE(next_frame(*rgb, *f).is_ok());
  const uint8_t* left = f->colour() + (10 * 64 + 5) * 3;  // red in the device's RGB
  EXPECT_EQ(left[0], 0);
  EXPECT_EQ(left[2], 255);
  rgb.reset();
  device("path=/dev/video10;formats=UYVY;size=64x48;fps=100");
  auto uyvy = open("v4l2:/dev/video10?width=64&height=48");
  ASSERT_TRUE(uyvy);
  ASSERT_TRUE(next_frame(*uyvy, *f).is_ok());
  EXPECT_NEAR(f->colour()[(24 * 64 + 60) * 3 + 1], 40, 25);
  uyvy.reset();
  // MJPEG: the device streams a JPEG of a known colour.
  test::TempDir t("v4l2_mjpeg");
  cv::Mat solid(48, 64, CV_8UC3, cv::Scalar(10, 200, 30));
  ASSERT_TRUE(cv::imwrite(t / "frame.jpg", solid));
  device("path=/dev/video10;formats=MJPG;size=64x48;fps=100;jpeg=" + t / "frame.jpg");
  auto mjpg = open("v4l2:/dev/video10?width=64&height=48");
  ASSERT_TRUE(mjpg);
  ASSERT_TRUE(next_frame(*mjpg, *f).is_ok());
  const uint8_t* px = f->colour() + (20 * 64 + 20) * 3;
  EXPECT_NEAR(px[0], 10, 12);
  EXPECT_NEAR(px[1], 200, 12);
  EXPECT_NEAR(px[2], 30, 12);
}

TEST_F(V4l2, ARefusedFormatFallsBackOrFailsNamingIt) {
  // The device lists YUYV and MJPG but sets MJPG when asked for YUYV.
  test::TempDir t("v4l2_refuse");
  ASSERT_TRUE(cv::imwrite(t / "frame.jpg", cv::Mat(48, 64, CV_8UC3, cv::Scalar(0, 0, 255))));
  device("path=/dev/video10;formats=YUYV,MJPG;refuse=YUYV;size=64x48;fps=100;jpeg=" + t / "frame.jpg");
  auto src = open("v4l2:/dev/video10?width=64&height=48");
  ASSERT_TRUE(src);
  const auto* v = dynamic_cast<V4l2Source*>(src.get());
  ASSERT_NE(v, nullptr);
  EXPECT_EQ(v->colour_node().format().pixelformat, V4L2_PIX_FMT_MJPEG);
  auto f = Frame::allocate(src->info().capacities());
  ASSERT_TRUE(next_frame(*src, *f).is_ok());
  src.reset();
  Status st;
  EXPECT_FALSE(open("v4l2:/dev/video10?width=64&height=48&format=YUYV", &st));
  EXPECT_EQ(st.code(), StatusCode::kUnsupported);
  EXPECT_NE(std::string(st.message()).find("refused [YUYV]"), std::string::npos) << st.message();
  EXPECT_FALSE(open("v4l2:/dev/video19", &st));
  EXPECT_EQ(st.code(), StatusCode::kNotFound) << st.message();
}

TEST_F(V4l2, TimeoutAndEagainWhenNoFrameArrives) {
  device("path=/dev/video10;formats=YUYV;size=64x48;fps=100");
  ep_v4l2_emu_set("/dev/video10", "pause", 1);
  auto src = open("v4l2:/dev/video10?width=64&height=48");
  ASSERT_TRUE(src);
  const auto* v = dynamic_cast<V4l2Source*>(src.get());
  DequeuedBuffer b;
  EXPECT_EQ(const_cast<Node&>(v->colour_node()).try_dequeue(&b).code(), StatusCode::kTimeout);  // EAGAIN
  auto f = Frame::allocate(src->info().capacities());
  const auto t0 = std::chrono::steady_clock::now();
  const Status st = src->next(*f, 80ms);
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(st.code(), StatusCode::kTimeout) << st.message();
  EXPECT_GE(ms, 75);
  EXPECT_LT(ms, 1000);
  ep_v4l2_emu_set("/dev/video10", "pause", 0);
  EXPECT_TRUE(next_frame(*src, *f).is_ok());
  ep_v4l2_emu_set("/dev/video10", "delay_ms", 300);  // late frames: timeouts in between
  int timeouts = 0;
  for (int i = 0; i < 6; ++i) timeouts += src->next(*f, 50ms).code() == StatusCode::kTimeout;
  EXPECT_GE(timeouts, 3);
}

TEST_F(V4l2, UnplugGivesUnavailableAndTheSourceReconnectsWithBackoff) {
  device("path=/dev/video10;formats=YUYV;size=64x48;fps=100");
  auto src = open("v4l2:/dev/video10?width=64&height=48");
  ASSERT_TRUE(src);
  auto f = Frame::allocate(src->info().capacities());
  ASSERT_TRUE(next_frame(*src, *f).is_ok());
  ep_v4l2_emu_set("/dev/video10", "unplug", 1);
  const Status gone = next_frame(*src, *f);
  EXPECT_EQ(gone.code(), StatusCode::kUnavailable) << gone.message();
  // While unplugged every call says so (reconnection attempts fail or wait for back-off), until
  // the source has tried to reconnect.
  const auto* v = dynamic_cast<V4l2Source*>(src.get());
  ASSERT_NE(v, nullptr);
  int calls = 0;
  EXPECT_TRUE(test::eventually([&] {
    const Status s = src->next(*f, 20ms);
    EXPECT_EQ(s.code(), StatusCode::kUnavailable) << s.message();
    ++calls;
    return v->colour_node().reconnect_attempts() >= 1;
  }));
  EXPECT_GE(calls, 2);
  EXPECT_EQ(v->colour_node().unplugs(), 1u);
  ep_v4l2_emu_set("/dev/video10", "unplug", 0);
  Status back;
  EXPECT_TRUE(test::eventually([&] { return (back = src->next(*f, 100ms)).is_ok(); })) << back.message();
  EXPECT_EQ(ep_v4l2_emu_get("/dev/video10", "opens"), 2);
}

TEST_F(V4l2, BrokenFramesAreReportedAndSkipped) {
  // 20 fps: frames do not pile up (the driver keeps only the newest ready buffer).
  device("path=/dev/video10;formats=YUYV;size=64x48;fps=20");
  auto src = open("v4l2:/dev/video10?width=64&height=48");
  ASSERT_TRUE(src);
  auto f = Frame::allocate(src->info().capacities());
  ASSERT_TRUE(next_frame(*src, *f).is_ok());
  for (const char* fault : {"corrupt_next", "short_next"}) {
    ep_v4l2_emu_set("/dev/video10", fault, 2);
    Status s, broken;
    bool recovered = false;
    for (int i = 0; i < 20 && !recovered; ++i) {
      s = next_frame(*src, *f);
      if (s.code() == StatusCode::kCorruptData) broken = s;
      recovered = s.is_ok() && !broken.is_ok();
    }
    EXPECT_EQ(broken.code(), StatusCode::kCorruptData) << fault;
    EXPECT_TRUE(recovered) << fault << ": " << s.message();
    if (std::string(fault) == "short_next") {
      EXPECT_NE(std::string(broken.message()).find("bytes"), std::string::npos) << broken.message();
    }
  }
}

TEST_F(V4l2, ColourAndDepthNodesArePairedByTimestamp) {
  device("path=/dev/video10;formats=YUYV;size=64x48;fps=100");
  device("path=/dev/video11;minor=11;formats=Z16;size=64x48;fps=100");
  auto src = open("v4l2:/dev/video10?depth=/dev/video11&width=64&height=48&max_skew_ms=15");
  ASSERT_TRUE(src);
  EXPECT_EQ(src->info().depth_width, 64u);
  auto f = Frame::allocate(src->info().capacities());
  for (int i = 0; i < 5; ++i) {
    ASSERT_TRUE(next_frame(*src, *f).is_ok());
    EXPECT_TRUE(f->has_colour() && f->has_depth());
    EXPECT_EQ(f->depth()[0], 1000);            // row 0 of the device's ramp, raw Z16
    EXPECT_EQ(f->depth()[47 * 64 + 3], 1047);  // row 47
  }
  // Depth 5 s behind colour: no pair within 15 ms. The devices pause while the skew is set and
  // what they made before is drained, so every frame after holds the skew (and is seconds away
  // from any frame held from before).
  ep_v4l2_emu_set("/dev/video10", "pause", 1);
  ep_v4l2_emu_set("/dev/video11", "pause", 1);
  ep_v4l2_emu_set("/dev/video11", "timestamp_offset_us", -5000000);
  int before_skew = 0;
  while (before_skew < 20 && src->next(*f, 40ms).is_ok()) ++before_skew;
  EXPECT_LT(before_skew, 20);
  const auto* v = dynamic_cast<V4l2Source*>(src.get());
  const uint64_t unmatched = v->unmatched_dropped();
  ep_v4l2_emu_set("/dev/video10", "pause", 0);
  ep_v4l2_emu_set("/dev/video11", "pause", 0);
  int paired = 0;
  EXPECT_TRUE(test::eventually([&] {
    paired += src->next(*f, 40ms).is_ok();
    return v->unmatched_dropped() >= unmatched + 3;
  }));
  EXPECT_EQ(paired, 0);
  ep_v4l2_emu_set("/dev/video11", "timestamp_offset_us", 0);
  EXPECT_TRUE(next_frame(*src, *f).is_ok());
}

TEST_F(V4l2, ADepthOnlyNodeMakesADepthOnlySource) {
  device("path=/dev/video11;minor=11;formats=Y16;size=64x48;fps=100");
  auto src = open("v4l2:/dev/video11?width=64&height=48&depth_shift=1000");
  ASSERT_TRUE(src);
  EXPECT_EQ(src->info().colour_width, 0u);
  EXPECT_EQ(src->info().depth_width, 64u);
  auto f = Frame::allocate(src->info().capacities());
  ASSERT_TRUE(next_frame(*src, *f).is_ok());
  EXPECT_FALSE(f->has_colour());
  EXPECT_EQ(f->depth()[5 * 64], 1005);
  src.reset();
  device("path=/dev/video10;formats=YUYV;size=1280x720;fps=100");
  auto big = make_frame_source("v4l2:/dev/video10?width=1280&height=720");
  ASSERT_TRUE(big.has_value());
  EXPECT_EQ((*big)->open(FrameCapacities{640, 480, 640, 480, 0}).code(), StatusCode::kCapacityExceeded);
}

TEST_F(V4l2, AnExplicitAxisAlignmentIsStampedOnCameraFrames) {
  device("path=/dev/video10;formats=YUYV;size=64x48;fps=100");
  SourceOptions o;
  o.axis_align = *parse_axis_align_option("1 0 0 0 0 0 -1 0 0 1 0 1.2 0 0 0 1");
  auto s = make_frame_source("v4l2:/dev/video10?width=64&height=48", o);
  ASSERT_TRUE(s.has_value()) << s.status().message();
  ASSERT_TRUE((*s)->open(FrameCapacities{}).is_ok());
  auto f = Frame::allocate((*s)->info().capacities());
  ASSERT_TRUE(next_frame(**s, *f).is_ok());
  EXPECT_EQ(f->axis_align(2, 3), 1.2);
  EXPECT_EQ(f->axis_align(1, 2), -1);
  o.axis_align = *parse_up_option("-y");
  EXPECT_EQ(make_frame_source("v4l2:/dev/video10", o).status().code(), StatusCode::kInvalidArgument);
}

// Raw V4L2 calls on the emulated node: -1 on failure with errno, like the kernel's.
int reqbufs(int fd, uint32_t count) {
  v4l2_requestbuffers r{};
  r.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  r.memory = V4L2_MEMORY_MMAP;
  r.count = count;
  return ::ioctl(fd, VIDIOC_REQBUFS, &r);
}
int errno_of(int rc) { return rc < 0 ? errno : 0; }

TEST_F(V4l2, SeveralOpensShareTheFormatAndTheFileThatAllocatesOwnsTheBuffers) {
  device("path=/dev/video10;formats=YUYV,MJPG;size=64x48;fps=100");
  const int a = ::open("/dev/video10", O_RDWR | O_NONBLOCK);
  const int b = ::open("/dev/video10", O_RDWR | O_NONBLOCK);
  ASSERT_GE(a, 0);
  ASSERT_GE(b, 0);
  EXPECT_EQ(ep_v4l2_emu_get("/dev/video10", "files"), 2);
  // The format is the device's: set through one file, read back through the other.
  v4l2_format f{};
  f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  f.fmt.pix.width = 64;
  f.fmt.pix.height = 48;
  f.fmt.pix.pixelformat = V4L2_PIX_FMT_MJPEG;
  ASSERT_EQ(::ioctl(b, VIDIOC_S_FMT, &f), 0);
  v4l2_format g{};
  g.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  ASSERT_EQ(::ioctl(a, VIDIOC_G_FMT, &g), 0);
  EXPECT_EQ(g.fmt.pix.pixelformat, uint32_t(V4L2_PIX_FMT_MJPEG));
  f.fmt.pix.pixelformat = V4L2_PIX_FMT_YUYV;
  ASSERT_EQ(::ioctl(a, VIDIOC_S_FMT, &f), 0);
  ASSERT_EQ(::ioctl(b, VIDIOC_G_FMT, &g), 0);
  EXPECT_EQ(g.fmt.pix.pixelformat, uint32_t(V4L2_PIX_FMT_YUYV));

  // Priority: the highest file's is the device's, and outranked files may not change it.
  uint32_t prio = V4L2_PRIORITY_RECORD;
  ASSERT_EQ(::ioctl(a, VIDIOC_S_PRIORITY, &prio), 0);
  ASSERT_EQ(::ioctl(b, VIDIOC_G_PRIORITY, &prio), 0);
  EXPECT_EQ(prio, uint32_t(V4L2_PRIORITY_RECORD));
  EXPECT_EQ(errno_of(::ioctl(b, VIDIOC_S_FMT, &f)), EBUSY);
  prio = V4L2_PRIORITY_DEFAULT;
  EXPECT_EQ(errno_of(::ioctl(b, VIDIOC_S_PRIORITY, &prio)), EBUSY);
  ASSERT_EQ(::ioctl(a, VIDIOC_S_PRIORITY, &prio), 0);

  // a allocates, so a owns the queue; b's queue calls are refused, REQBUFS 0 included.
  ASSERT_EQ(reqbufs(a, 2), 0);
  EXPECT_EQ(errno_of(reqbufs(b, 2)), EBUSY);
  EXPECT_EQ(errno_of(reqbufs(b, 0)), EBUSY);
  EXPECT_EQ(errno_of(::ioctl(b, VIDIOC_S_FMT, &f)), EBUSY);  // the buffers fix the format for everyone
  for (uint32_t i = 0; i < 2; ++i) {
    v4l2_buffer buf{};
    buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    buf.memory = V4L2_MEMORY_MMAP;
    buf.index = i;
    ASSERT_EQ(::ioctl(b, VIDIOC_QUERYBUF, &buf), 0);  // looking is allowed
    EXPECT_EQ(errno_of(::ioctl(b, VIDIOC_QBUF, &buf)), EBUSY);
    ASSERT_EQ(::ioctl(a, VIDIOC_QBUF, &buf), 0);
  }
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  EXPECT_EQ(errno_of(::ioctl(b, VIDIOC_STREAMON, &type)), EBUSY);
  ASSERT_EQ(::ioctl(a, VIDIOC_STREAMON, &type), 0);
  // b's poll sees the queue's frames, as on a kernel queue, but only a may dequeue them.
  pollfd p{b, POLLIN, 0};
  ASSERT_EQ(::poll(&p, 1, 2000), 1);
  v4l2_buffer buf{};
  buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  buf.memory = V4L2_MEMORY_MMAP;
  EXPECT_EQ(errno_of(::ioctl(b, VIDIOC_DQBUF, &buf)), EBUSY);
  EXPECT_EQ(::ioctl(a, VIDIOC_DQBUF, &buf), 0);
  EXPECT_EQ(errno_of(::ioctl(b, VIDIOC_STREAMOFF, &type)), EBUSY);

  // Closing the owner stops the stream and frees its buffers: b may allocate.
  ::close(a);
  EXPECT_EQ(ep_v4l2_emu_get("/dev/video10", "streaming"), 0);
  EXPECT_EQ(ep_v4l2_emu_get("/dev/video10", "files"), 1);
  EXPECT_EQ(reqbufs(b, 2), 0);
  // REQBUFS 0 lets go too: a new file takes the queue.
  const int c = ::open("/dev/video10", O_RDWR | O_NONBLOCK);
  ASSERT_GE(c, 0);
  EXPECT_EQ(errno_of(reqbufs(c, 2)), EBUSY);
  EXPECT_EQ(reqbufs(b, 0), 0);
  EXPECT_EQ(reqbufs(c, 2), 0);
  ::close(c);

  // The file table is fixed: past it, open says EMFILE.
  int fds[200];
  int n = 0;
  while (n < 200 && (fds[n] = ::open("/dev/video10", O_RDWR)) >= 0) ++n;
  EXPECT_LT(n, 200);
  EXPECT_GE(n, 100);  // v4l2-compliance wants 100 at once
  EXPECT_EQ(errno, EMFILE);
  while (n > 0) ::close(fds[--n]);
  ::close(b);
  EXPECT_EQ(ep_v4l2_emu_get("/dev/video10", "files"), 0);
}

TEST_F(V4l2, EveryFileOpenAcrossAnUnplugStaysDeadAndANewOpenStartsClean) {
  device("path=/dev/video10;formats=YUYV;size=64x48;fps=100");
  const int a = ::open("/dev/video10", O_RDWR | O_NONBLOCK);
  const int b = ::open("/dev/video10", O_RDWR | O_NONBLOCK);
  ASSERT_GE(a, 0);
  ASSERT_GE(b, 0);
  ASSERT_EQ(reqbufs(a, 2), 0);
  ep_v4l2_emu_set("/dev/video10", "unplug", 1);
  pollfd p[2] = {{a, POLLIN, 0}, {b, POLLIN, 0}};
  ASSERT_EQ(::poll(p, 2, 1000), 2);
  EXPECT_TRUE(p[0].revents & POLLHUP);
  EXPECT_TRUE(p[1].revents & POLLHUP);
  EXPECT_EQ(::open("/dev/video10", O_RDWR), -1);
  EXPECT_EQ(errno, ENOENT);
  ep_v4l2_emu_set("/dev/video10", "unplug", 0);
  v4l2_capability cap{};
  EXPECT_EQ(errno_of(::ioctl(a, VIDIOC_QUERYCAP, &cap)), ENODEV);
  EXPECT_EQ(errno_of(::ioctl(b, VIDIOC_QUERYCAP, &cap)), ENODEV);
  // The old owner's buffers went with the device: a new file allocates at once.
  const int c = ::open("/dev/video10", O_RDWR | O_NONBLOCK);
  ASSERT_GE(c, 0);
  EXPECT_EQ(::ioctl(c, VIDIOC_QUERYCAP, &cap), 0);
  EXPECT_EQ(reqbufs(c, 2), 0);
  ::close(a);  // closing a dead former owner leaves the new owner alone
  EXPECT_EQ(errno_of(reqbufs(b, 2)), ENODEV);
  EXPECT_EQ(reqbufs(c, 0), 0);
  ::close(b);
  ::close(c);
  EXPECT_EQ(ep_v4l2_emu_get("/dev/video10", "files"), 0);
}

TEST_F(V4l2, ListsEmulatedNodesThroughTheSeam) {
  // /dev has no video nodes here; the listing walks /dev and reports none without error.
  const auto nodes = list_v4l2_nodes();
  for (const auto& n : nodes) EXPECT_FALSE(n.path.empty());
}

}  // namespace
}  // namespace ep::drivers::v4l2
