// embodied devices: the Vulkan devices the runtime can use and the cameras the drivers find (each
// camera scheme of drivers/source_registry.h: V4L2 capture nodes, OpenNI2 devices, libcamera
// cameras), saying plainly when there are none.
#include <cstdio>
#include <optional>

#include "tools/embodied/command.h"
#include "tools/embodied/command_line.h"
#include "embodied/drivers/source_registry.h"
#include "embodied/vk/context.h"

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

  for (const drivers::SourceScheme& scheme : drivers::source_schemes()) {
    if (scheme.kind != drivers::SourceKind::kCamera) continue;
    std::printf("\n%s:\n", scheme.title);
    if (!scheme.list) {
      std::printf("  not built (%s was missing)\n", scheme.package);
      continue;
    }
    auto list = scheme.list();
    if (!list) {
      std::printf("  unavailable: %s\n", list.status().message());
      continue;
    }
    for (const drivers::CameraListing& c : list->cameras) {
      if (c.description.empty()) std::printf("  %s\n", c.uri.c_str());
      else std::printf("  %-25s %s\n", c.uri.c_str(), c.description.c_str());
    }
    if (list->cameras.empty()) std::printf("  %s\n", list->when_none.c_str());
    cameras += int(list->cameras.size());
  }

  if (cameras == 0) {
    std::printf("\nNo camera found. Recorded and generated inputs still work: --source %s,\n%s.\n",
                drivers::source_usages(drivers::SourceKind::kGenerated).c_str(),
                drivers::source_usages(drivers::SourceKind::kRecording).c_str());
  }
  return 0;
}

}  // namespace ep::cli
