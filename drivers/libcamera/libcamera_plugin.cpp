// The libcamera driver as a loadable module (drivers/plugin/camera_plugin.h).
#include "embodied/drivers/libcamera/libcamera_source.h"
#include "embodied/drivers/plugin/camera_plugin.h"

namespace ep::drivers {
namespace {

Expected<CameraList> list() {
  EP_ASSIGN_OR_RETURN(auto ids, list_libcamera_cameras());
  CameraList l;
  for (const std::string& id : ids) l.cameras.push_back({"libcamera:" + id, ""});
  l.when_none = std::string("none (libcamera ") + libcamera_build_version() + " found no /dev/media* camera)";
  return l;
}

const CameraPlugin kPlugin{kCameraPluginBuild, "libcamera", make_libcamera_source, list, libcamera_build_version};

}  // namespace
}  // namespace ep::drivers

extern "C" __attribute__((visibility("default"))) const ep::drivers::CameraPlugin* ep_camera_plugin() {
  return &ep::drivers::kPlugin;
}
