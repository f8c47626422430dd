#include "tools/embodied/installed_data.h"

#include <filesystem>
#include <system_error>

namespace ep::cli {

namespace fs = std::filesystem;

std::string installed_data_dir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec) return "";
  // EP_DATA_DIR_FROM_BINDIR: the install layout's relative path (tools/CMakeLists.txt).
  const fs::path dir = (exe.parent_path() / EP_DATA_DIR_FROM_BINDIR).lexically_normal();
  return fs::is_directory(dir, ec) ? dir.string() : "";
}

std::string installed_demo_model() {
  const std::string dir = installed_data_dir();
  if (dir.empty()) return "";
  std::error_code ec;
  const std::string model = dir + "/models/demo-detection.epm";
  return fs::is_regular_file(model, ec) ? model : "";
}

}  // namespace ep::cli
