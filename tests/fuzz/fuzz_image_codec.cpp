// JPEG and PNG bytes from a recording or a camera: any bytes give a decoded image of the size
// the header announced or a clear error, never a crash or a write past the buffer.
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "embodied/io/image_codec.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::span<const uint8_t> bytes(data, size);
  auto info = ep::io::read_image_info(bytes, "fuzz");
  if (!info.has_value()) return 0;
  // Large announced sizes are refused by the caller's capacity; keep the fuzzer's memory small.
  const uint64_t pixels = uint64_t(info->width) * info->height;
  if (pixels == 0 || pixels > (1u << 20)) return 0;
  std::vector<uint8_t> bgr(pixels * 3);
  (void)ep::io::decode_bgr8(bytes, bgr.data(), info->width, info->height, "fuzz");
  std::vector<uint16_t> grey(pixels);
  (void)ep::io::decode_grey16(bytes, grey.data(), info->width, info->height, "fuzz");
  return 0;
}
