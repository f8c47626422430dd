// Scene manifests are user files: any bytes must give a manifest or a clear error, never a crash.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "embodied/drivers/recorded/manifest.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto m = ep::drivers::parse_manifest(text, "/scene", "fuzz.json");
  if (m.has_value() && m->views.empty()) __builtin_trap();  // a parsed manifest always has views
  return 0;
}
