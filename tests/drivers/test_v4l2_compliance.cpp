// v4l2-compliance (Debian v4l-utils) run against the emulated device through LD_PRELOAD, with
// streaming tests, the multiple-open ones (a second open, priorities, 100 opens at once, and
// buffers owned by one file) included. Every test must pass: any failure fails this test.
#include <gtest/gtest.h>

#include <cstdio>
#include <regex>
#include <set>
#include <string>

namespace {

struct Result {
  int total = -1, succeeded = -1, failed = -1;
  std::set<std::string> failures;
  std::string output;
};

Result run_compliance(const std::string& spec, const std::string& dev) {
  Result r;
  const std::string cmd = "EP_V4L2_EMU='" + spec + "' LD_PRELOAD='" EP_V4L2_EMULATOR "' timeout 120 v4l2-compliance -d " +
                          dev + " -s 10 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  char line[4096];
  const std::regex total(R"(Total for .*: (\d+), Succeeded: (\d+), Failed: (\d+))");
  const std::regex fail(R"(^\s*(test .*): FAIL)");
  while (std::fgets(line, sizeof line, p)) {
    r.output += line;
    std::smatch m;
    const std::string s(line);
    if (std::regex_search(s, m, total)) {
      r.total = std::stoi(m[1]);
      r.succeeded = std::stoi(m[2]);
      r.failed = std::stoi(m[3]);
    } else if (std::regex_search(s, m, fail)) {
      r.failures.insert(m[1]);
    }
  }
  pclose(p);
  return r;
}

void check(const std::string& spec, const std::string& dev) {
  // v4l-utils is one of the project's dependencies (tools/install_deps.sh): its absence fails.
  ASSERT_EQ(std::system("command -v v4l2-compliance > /dev/null 2>&1"), 0) << "v4l2-compliance not installed";
  const Result r = run_compliance(spec, dev);
  ASSERT_GT(r.total, 0) << r.output;
  EXPECT_TRUE(r.failures.empty()) << r.output;
  EXPECT_EQ(r.failed, 0) << r.output;
  EXPECT_EQ(r.succeeded, r.total);
  std::printf("v4l2-compliance on %s: %d of %d passed\n", dev.c_str(), r.succeeded, r.total);
}

TEST(V4l2Compliance, ColourDeviceWithYuyvAndMjpeg) {
  check("path=/dev/video20;minor=20;formats=YUYV,MJPG;size=640x480;fps=30", "/dev/video20");
}

TEST(V4l2Compliance, DepthDeviceWithZ16AndY16) {
  check("path=/dev/video21;minor=21;formats=Z16,Y16;size=848x480;fps=30", "/dev/video21");
}

}  // namespace
