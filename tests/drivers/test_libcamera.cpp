// libcamera: what this machine allows. The build links the driver against Debian's 0.0.3,
// guarded by the version header; with no /dev/media* the camera manager starts and lists no
// camera, and opening a source fails with a clear kNotFound instead of crashing.
#include <gtest/gtest.h>

#include <libcamera/version.h>

#include "embodied/drivers/libcamera/libcamera_source.h"
#include "embodied/drivers/source_factory.h"

namespace ep::drivers {
namespace {

TEST(Libcamera, BuiltAgainstTheGuardedVersion) {
  char want[32];
  std::snprintf(want, sizeof want, "%d.%d.%d", LIBCAMERA_VERSION_MAJOR, LIBCAMERA_VERSION_MINOR, LIBCAMERA_VERSION_PATCH);
  EXPECT_STREQ(libcamera_build_version(), want);
}

TEST(Libcamera, NoCameraGivesAClearError) {
  auto cameras = list_libcamera_cameras();
  ASSERT_TRUE(cameras.has_value()) << cameras.status().message();
  if (!cameras->empty()) GTEST_SKIP() << "this machine has a camera: " << cameras->front();
  for (const char* uri : {"libcamera:", "libcamera:/base/soc/i2c0mux/i2c@1/imx219@10"}) {
    auto s = make_frame_source(uri);
    ASSERT_TRUE(s.has_value()) << s.status().message();
    const Status st = (*s)->open(FrameCapacities{});
    EXPECT_EQ(st.code(), StatusCode::kNotFound) << st.message();
    EXPECT_NE(std::string(st.message()).find("no camera"), std::string::npos) << st.message();
    auto f = Frame::allocate(FrameCapacities{16, 16, 16, 16, 0});
    EXPECT_EQ((*s)->next(*f, std::chrono::milliseconds(10)).code(), StatusCode::kUnavailable);
  }
  EXPECT_FALSE(make_frame_source("libcamera:?size=1").has_value());
}

}  // namespace
}  // namespace ep::drivers
