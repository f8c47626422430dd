#include "embodied/drivers/plugin/plugin_loader.h"

#include <dlfcn.h>
#include <sys/stat.h>

#include <cstdlib>
#include <cstring>
#include <mutex>
#include <vector>

#include "embodied/core/alloc_stats.h"

namespace ep::drivers {
namespace {

std::vector<std::string> search_dirs() {
  if (const char* env = std::getenv("EP_DRIVER_PLUGIN_DIR"); env && *env) return {env};
#ifdef EP_PLUGIN_BUILD_DIR
  return {EP_PLUGIN_BUILD_DIR, EP_PLUGIN_INSTALL_DIR};
#else
  return {EP_PLUGIN_INSTALL_DIR};
#endif
}

bool is_file(const std::string& p) {
  struct stat st {};
  return ::stat(p.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

struct Loaded {
  std::string scheme;
  Expected<const CameraPlugin*> plugin = Status(StatusCode::kInternal, "not loaded");
};

Expected<const CameraPlugin*> load_once(const std::string& scheme) {
  const std::string file = "libep_camera_" + scheme + ".so";
  std::string path;
  for (const std::string& d : search_dirs()) {
    if (is_file(d + "/" + file)) {
      path = d + "/" + file;
      break;
    }
  }
  if (path.empty()) {
    return Status::error(StatusCode::kUnsupported, "%s: the %s camera driver (%s) is not installed; searched %s",
                         scheme.c_str(), scheme.c_str(), file.c_str(), camera_plugin_search_path().c_str());
  }
  alloc::ScopeGuard driver(alloc::Scope::kDriver);  // the dynamic loader and the driver's start-up
  void* handle = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!handle) {
    return Status::error(StatusCode::kUnsupported, "%s: the camera driver cannot be loaded: %s", scheme.c_str(),
                         ::dlerror());
  }
  auto entry = reinterpret_cast<CameraPluginEntry>(::dlsym(handle, kCameraPluginSymbol));
  const CameraPlugin* p = entry ? entry() : nullptr;
  if (!p || !p->build || std::strcmp(p->build, kCameraPluginBuild) != 0 || !p->scheme || scheme != p->scheme ||
      !p->make) {
    ::dlclose(handle);
    return Status::error(StatusCode::kUnsupported, "%s: '%s' is not a camera driver of this build (%s; this is %s)",
                         scheme.c_str(), path.c_str(), p && p->build ? p->build : "no entry", kCameraPluginBuild);
  }
  return p;  // stays loaded for the life of the process
}

}  // namespace

std::string camera_plugin_search_path() {
  std::string s;
  for (const std::string& d : search_dirs()) s += (s.empty() ? "" : ":") + d;
  return s;
}

Expected<const CameraPlugin*> load_camera_plugin(const std::string& scheme) {
  static std::mutex mutex;
  static std::vector<Loaded> loaded;  // a few schemes at most, filled at start-up
  std::lock_guard<std::mutex> lock(mutex);
  for (const Loaded& l : loaded)
    if (l.scheme == scheme) return l.plugin;
  loaded.push_back({scheme, load_once(scheme)});
  return loaded.back().plugin;
}

}  // namespace ep::drivers
