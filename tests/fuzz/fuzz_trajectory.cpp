// TUM trajectories (files and the live odometry stream), TUM index lists and per-frame matrix
// lists: any bytes give poses or a clear error; interpolating a parsed trajectory stays finite.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "embodied/drivers/pose/matrix_list_pose_source.h"
#include "embodied/drivers/pose/tum_trajectory.h"
#include "embodied/drivers/recorded/layouts.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  using namespace ep::drivers;
  for (bool header : {false, true}) {
    TumParseOptions o;
    o.skip_first_line = header;
    auto t = parse_tum_trajectory(text, "fuzz", o);
    if (!t.has_value()) continue;
    const double t0 = t->front().timestamp, t1 = t->back().timestamp;
    for (double w : {0.0, 0.25, 0.5, 1.0}) {
      auto m = interpolate_tum(*t, t0 + w * (t1 - t0));
      if (m.has_value() && !std::isfinite(m->sum()) && std::isfinite(t1 - t0)) __builtin_trap();
    }
  }
  (void)parse_tum_list(text, "fuzz");
  (void)parse_matrix_list(text, "fuzz");
  return 0;
}
