// The OpenNI2 driver through the synthetic OpenNI2 device driver, loaded by OpenNI2 itself from
// a private driver folder (LD_LIBRARY_PATH points at a copy of libOpenNI2.so.0 next to it):
// depth and colour, registration on, mirroring off, timeouts and disconnect/reconnect.
#include <dlfcn.h>
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "embodied/drivers/openni2/openni2_source.h"
#include "embodied/drivers/source_factory.h"

namespace ep::drivers {
namespace {

using namespace std::chrono_literals;
using Control = int (*)(const char*, int);

// The synthetic driver's control entry point, from the copy OpenNI2 loaded.
Control control() {
  void* h = dlopen(EP_OPENNI2_SYNTH_DRIVER, RTLD_NOW | RTLD_NOLOAD);
  return h ? reinterpret_cast<Control>(dlsym(h, "ep_synth_oni_control")) : nullptr;
}

Status next_frame(FrameSource& s, Frame& f, std::chrono::milliseconds budget = 3000ms) {
  const auto end = std::chrono::steady_clock::now() + budget;
  Status st;
  do {
    st = s.next(f, 100ms);
  } while ((st.code() == StatusCode::kTimeout || st.code() == StatusCode::kUnavailable) &&
           std::chrono::steady_clock::now() < end);
  return st;
}

class OpenNi2 : public ::testing::Test {
 protected:
  void SetUp() override {
    auto s = make_frame_source("openni2:");
    ASSERT_TRUE(s.has_value()) << s.status().message();
    source_ = std::move(*s);
    const Status st = source_->open(FrameCapacities{});
    // Built only with OpenNI2 present: a synthetic driver that does not load is a failure.
    ASSERT_TRUE(st.is_ok()) << (control() ? "" : "synthetic OpenNI2 driver not loaded: ") << st.message();
    ctl_ = control();
    ASSERT_NE(ctl_, nullptr);
    auto f = Frame::allocate(source_->info().capacities());
    ASSERT_TRUE(f.has_value());
    frame_ = std::move(*f);
  }
  void TearDown() override {
    if (ctl_) {
      ctl_("connect", 0);
      ctl_("pause", 0);
    }
    if (source_) source_->close();
  }
  std::unique_ptr<FrameSource> source_;
  Control ctl_ = nullptr;
  Frame frame_;
};

TEST_F(OpenNi2, DepthAndColourWithRegistrationAndMirroringOff) {
  const SourceInfo& info = source_->info();
  EXPECT_TRUE(info.live);
  EXPECT_EQ(info.depth_width, 160u);
  EXPECT_EQ(info.colour_width, 160u);
  EXPECT_EQ(info.depth_shift, 1000.f);
  ASSERT_TRUE(next_frame(*source_, frame_).is_ok());
  EXPECT_EQ(frame_.depth()[77], 1500);
  const uint8_t* px = frame_.colour() + 3 * 1234;
  EXPECT_EQ(px[0], 50);   // B
  EXPECT_EQ(px[1], 100);  // G
  EXPECT_EQ(px[2], 200);  // R
  auto* oni = dynamic_cast<OpenNi2Source*>(source_.get());
  ASSERT_NE(oni, nullptr);
  EXPECT_TRUE(oni->registration_enabled());
  EXPECT_EQ(ctl_("registration", 0), 1);  // ONI_IMAGE_REGISTRATION_DEPTH_TO_COLOR
  EXPECT_FALSE(oni->mirroring_enabled());
  EXPECT_EQ(ctl_("depth_mirroring", 0), 0);
  // Registered: depth uses the colour intrinsics; both from the fields of view.
  EXPECT_EQ(frame_.depth_cam2img, frame_.cam2img);
  EXPECT_NEAR(frame_.cam2img(0, 0), 80.0 / std::tan(1.0225 / 2), 1e-3);
}

TEST_F(OpenNi2, PausedDeviceTimesOut) {
  ASSERT_TRUE(next_frame(*source_, frame_).is_ok());
  ctl_("pause", 1);
  std::this_thread::sleep_for(30ms);
  (void)source_->next(frame_, 20ms);  // a frame still in flight
  EXPECT_EQ(source_->next(frame_, 60ms).code(), StatusCode::kTimeout);
  ctl_("pause", 0);
  EXPECT_TRUE(next_frame(*source_, frame_).is_ok());
}

TEST_F(OpenNi2, DisconnectGivesUnavailableAndTheDeviceIsReopened) {
  ASSERT_TRUE(next_frame(*source_, frame_).is_ok());
  const int opens = ctl_("opens", 0);
  ctl_("disconnect", 0);
  Status s;
  for (int i = 0; i < 20 && (s = source_->next(frame_, 50ms)).code() != StatusCode::kUnavailable; ++i) {
  }
  EXPECT_EQ(s.code(), StatusCode::kUnavailable) << s.message();
  EXPECT_EQ(dynamic_cast<OpenNi2Source*>(source_.get())->disconnects(), 1u);
  std::this_thread::sleep_for(150ms);
  EXPECT_EQ(source_->next(frame_, 50ms).code(), StatusCode::kUnavailable);  // reopen fails while gone
  ctl_("connect", 0);
  const Status back = next_frame(*source_, frame_, 5000ms);
  EXPECT_TRUE(back.is_ok()) << back.message();
  EXPECT_GT(ctl_("opens", 0), opens);
  EXPECT_EQ(frame_.depth()[0], 1500);
}

TEST(OpenNi2Devices, ListsTheSyntheticDevice) {
  auto list = list_openni2_devices();
  ASSERT_TRUE(list.has_value()) << list.status().message();
  bool found = false;
  for (const auto& d : *list) found = found || d.uri == "synth://0";
  EXPECT_TRUE(found) << (control() ? "synth://0 not listed" : "synthetic OpenNI2 driver not loaded");
}

}  // namespace
}  // namespace ep::drivers
