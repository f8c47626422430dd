// `embodied devices`: lists the Vulkan device and says clearly that no camera is present; with
// the emulated V4L2 device preloaded it lists that node with its --source URI.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

namespace {

std::string run(const std::string& env) {
  std::string out;
  FILE* p = popen((env + " LTTNG_UST_REGISTER_TIMEOUT=0 '" EP_EMBODIED "' devices 2>&1; echo \"exit=$?\"").c_str(), "r");
  if (!p) return out;
  char buf[1024];
  while (std::fgets(buf, sizeof buf, p)) out += buf;
  pclose(p);
  return out;
}

TEST(DevicesCommand, ListsVulkanDevicesAndSaysWhenThereIsNoCamera) {
  const std::string out = run("");
  EXPECT_NE(out.find("Vulkan devices:"), std::string::npos) << out;
  EXPECT_NE(out.find("V4L2 capture nodes:"), std::string::npos) << out;
  EXPECT_NE(out.find("OpenNI2 devices:"), std::string::npos) << out;
  EXPECT_NE(out.find("libcamera cameras:"), std::string::npos) << out;
  EXPECT_NE(out.find("exit=0"), std::string::npos) << out;
  if (out.find("v4l2:/dev/") == std::string::npos && out.find("openni2:") == std::string::npos) {
    EXPECT_NE(out.find("No camera found"), std::string::npos) << out;
  }
}

TEST(DevicesCommand, ListsAnEmulatedV4l2Node) {
  const std::string out =
      run("EP_V4L2_EMU='path=/dev/video7;minor=7;formats=YUYV,MJPG;size=640x480;card=Test camera' LD_PRELOAD='" EP_V4L2_EMULATOR "'");
  EXPECT_NE(out.find("v4l2:/dev/video7"), std::string::npos) << out;
  EXPECT_NE(out.find("Test camera"), std::string::npos) << out;
  EXPECT_NE(out.find("YUYV,MJPG"), std::string::npos) << out;
  EXPECT_EQ(out.find("No camera found"), std::string::npos) << out;
}

}  // namespace
