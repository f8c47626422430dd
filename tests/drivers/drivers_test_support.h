// Helpers shared by the driver tests: the shared data folder, temp folders, small file writers.
#pragma once

#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include <unistd.h>

namespace ep::drivers::test {

// $EP_SOURCE_DIR/../shared/data, or "" when absent.
inline std::string shared_data() {
  const char* src = std::getenv("EP_SOURCE_DIR");
  if (!src) return {};
  const std::filesystem::path p = std::filesystem::path(src) / ".." / "shared" / "data";
  std::error_code ec;
  return std::filesystem::is_directory(p, ec) ? std::filesystem::canonical(p, ec).string() : std::string();
}

#define EP_REQUIRE_SHARED_DATA(sub)                                                   \
  const std::string data_dir = ::ep::drivers::test::shared_data();                    \
  if (data_dir.empty() || !std::filesystem::exists(data_dir + "/" + (sub)))           \
    GTEST_SKIP() << "shared data " << (sub) << " not present (../shared/data)";

// A fresh directory under the system temp dir, removed by the destructor.
class TempDir {
 public:
  explicit TempDir(const std::string& tag) {
    path_ = std::filesystem::temp_directory_path() /
            ("ep_" + tag + "_" + std::to_string(::getpid()) + "_" + std::to_string(counter()++));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string str() const { return path_.string(); }
  std::string operator/(const std::string& name) const { return (path_ / name).string(); }

 private:
  static int& counter() {
    static int c = 0;
    return c;
  }
  std::filesystem::path path_;
};

// Waits until `done()` holds, looking every millisecond for at most `limit`: a wait on what the
// code under test did, not a guess at how long it takes. Returns whether it held.
template <class Condition>
bool eventually(Condition done, std::chrono::milliseconds limit = std::chrono::seconds(10)) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (!done()) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return true;
}

inline void write_file(const std::string& path, const std::string& text) {
  std::filesystem::create_directories(std::filesystem::path(path).parent_path());
  std::ofstream f(path, std::ios::binary);
  f << text;
}

}  // namespace ep::drivers::test
