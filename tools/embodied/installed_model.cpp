#include "tools/embodied/installed_model.h"

#include <filesystem>
#include <system_error>

namespace ep::cli {

std::string installed_demo_model() {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec) return "";
  // EP_DEMO_MODEL_FROM_BINDIR: the install layout's relative path (tools/CMakeLists.txt).
  const fs::path model = exe.parent_path() / EP_DEMO_MODEL_FROM_BINDIR;
  return fs::is_regular_file(model, ec) ? model.lexically_normal().string() : "";
}

}  // namespace ep::cli
