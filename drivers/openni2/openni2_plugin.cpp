// The OpenNI2 driver as a loadable module (drivers/plugin/camera_plugin.h).
#include "embodied/drivers/openni2/openni2_source.h"
#include "embodied/drivers/plugin/camera_plugin.h"

namespace ep::drivers {
namespace {

Expected<CameraList> list() {
  EP_ASSIGN_OR_RETURN(auto devices, list_openni2_devices());
  CameraList l;
  for (const auto& d : devices) l.cameras.push_back({"openni2:" + d.uri, d.vendor + " " + d.name});
  l.when_none = "none";
  return l;
}

const CameraPlugin kPlugin{kCameraPluginBuild, "openni2", make_openni2_source, list, nullptr};

}  // namespace
}  // namespace ep::drivers

extern "C" __attribute__((visibility("default"))) const ep::drivers::CameraPlugin* ep_camera_plugin() {
  return &ep::drivers::kPlugin;
}
