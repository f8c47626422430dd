// embodied devices: the Vulkan devices the runtime can use and the cameras the drivers find
// (V4L2 capture nodes, OpenNI2 devices, libcamera cameras), saying plainly when there are none.
#include <cstdio>
#include <optional>

#include "tools/embodied/command.h"
#include "tools/embodied/command_line.h"
#include "embodied/vk/context.h"
#if EP_HAVE_V4L2
#include "embodied/drivers/v4l2/v4l2_source.h"
#endif
#if EP_HAVE_OPENNI2
#include "embodied/drivers/openni2/openni2_source.h"
#endif
#if EP_HAVE_LIBCAMERA
#include "embodied/drivers/libcamera/libcamera_source.h"
#endif

namespace ep::cli {

int cmd_devices(int argc, char** argv) {
  CommandLine cl("devices", "Lists Vulkan devices and cameras, with the --source URI of each camera.");
  if (std::optional<int> done = cl.parse(argc, argv)) return *done;
  int cameras = 0;
  std::printf("Vulkan devices:\n");
  auto vk = ep::vk::list_devices();
  if (!vk.has_value()) {
    std::printf("  none usable: %s\n", vk.status().message());
  } else if (vk->empty()) {
    std::printf("  none (install a Vulkan driver, e.g. mesa-vulkan-drivers for the CPU device)\n");
  } else {
    for (const auto& d : *vk)
      std::printf("  %-40s %-10s Vulkan %u.%u, %.1f GiB device-local\n", d.name.c_str(), d.type.c_str(),
                  d.api_version >> 22, (d.api_version >> 12) & 0x3ff, d.device_local_bytes / double(1ull << 30));
  }

  std::printf("\nV4L2 capture nodes:\n");
#if EP_HAVE_V4L2
  const auto nodes = ep::drivers::v4l2::list_v4l2_nodes();
  for (const auto& n : nodes)
    std::printf("  v4l2:%-20s %s (%s) formats %s\n", n.path.c_str(), n.card.c_str(), n.driver.c_str(), n.formats.c_str());
  if (nodes.empty()) std::printf("  none (no /dev/video* capture node)\n");
  cameras += int(nodes.size());
#else
  std::printf("  not built (libv4l-dev was missing)\n");
#endif

  std::printf("\nOpenNI2 devices:\n");
#if EP_HAVE_OPENNI2
  auto oni = ep::drivers::list_openni2_devices();
  if (!oni.has_value()) {
    std::printf("  unavailable: %s\n", oni.status().message());
  } else {
    for (const auto& d : *oni)
      std::printf("  openni2:%-17s %s %s\n", d.uri.c_str(), d.vendor.c_str(), d.name.c_str());
    if (oni->empty()) std::printf("  none\n");
    cameras += int(oni->size());
  }
#else
  std::printf("  not built (libopenni2-dev was missing)\n");
#endif

  std::printf("\nlibcamera cameras:\n");
#if EP_HAVE_LIBCAMERA
  auto lc = ep::drivers::list_libcamera_cameras();
  if (!lc.has_value()) {
    std::printf("  unavailable: %s\n", lc.status().message());
  } else {
    for (const auto& id : *lc) std::printf("  libcamera:%s\n", id.c_str());
    if (lc->empty()) std::printf("  none (libcamera %s found no /dev/media* camera)\n", ep::drivers::libcamera_build_version());
    cameras += int(lc->size());
  }
#else
  std::printf("  not built (libcamera-dev was missing)\n");
#endif

  if (cameras == 0)
    std::printf("\nNo camera found. Recorded and generated inputs still work: --source synthetic: (a rendered room),\n"
                "frames:DIR, scannet:DIR, tum:DIR, demo:DIR or manifest:FILE.\n");
  return 0;
}

}  // namespace ep::cli
