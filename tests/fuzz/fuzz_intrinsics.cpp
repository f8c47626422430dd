// Intrinsics and 4x4 matrix files, gravity vectors and source URIs: any bytes give a value or a
// clear error, never a crash.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "embodied/drivers/align/axis_alignment.h"
#include "embodied/drivers/recorded/matrix_text.h"
#include "embodied/drivers/source_uri.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  using namespace ep::drivers;
  auto k = parse_intrinsics_text(text, "fuzz");
  if (k.has_value() && !((*k)(0, 0) > 0)) __builtin_trap();
  (void)parse_matrix4_text(text, "fuzz");
  (void)parse_up_axis(text);
  auto u = parse_source_uri(text);
  if (u.has_value()) {
    (void)u->int_param("frames", 0, 0, 100);
    (void)u->double_param("fps", 0);
    (void)u->check_keys({"a", "b"});
  }
  return 0;
}
