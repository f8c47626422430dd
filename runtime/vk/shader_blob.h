// Embedded SPIR-V: every shader variant compiled at build time (cmake/Shaders.cmake).
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace ep::vk {

struct ShaderBlob {
  const char* name;
  const uint32_t* words;
  size_t word_count;
};

namespace shaders {
// Defined by the generated registry.
std::span<const ShaderBlob* const> all_shaders();
}  // namespace shaders

// nullptr when no variant of that name was built.
const ShaderBlob* find_shader(std::string_view name);

}  // namespace ep::vk
