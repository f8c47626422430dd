// --out unix:PATH|tcp:HOST:PORT[?options] from a command line or a config file: any text gives an
// endpoint within the options' bounds or a clear error, never a crash.
#include <cstddef>
#include <cstdint>
#include <string>

#include "embodied/service/line_broadcaster.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  (void)ep::service::is_broadcast_uri(text);
  auto e = ep::service::parse_broadcast_endpoint(text);
  if (e.has_value() && e->options.ring_bytes < 4096) __builtin_trap();
  return 0;
}
