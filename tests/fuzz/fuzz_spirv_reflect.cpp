// Fuzzes the SPIR-V reader: arbitrary words must give a Status, never a crash.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "embodied/vk/spirv_reflect.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::vector<uint32_t> words(size / 4);
  if (!words.empty()) std::memcpy(words.data(), data, words.size() * 4);
  (void)ep::vk::reflect_spirv(words);
  return 0;
}
