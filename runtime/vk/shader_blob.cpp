#include "embodied/vk/shader_blob.h"

namespace ep::vk {

const ShaderBlob* find_shader(std::string_view name) {
  for (const ShaderBlob* b : shaders::all_shaders()) {
    if (name == b->name) return b;
  }
  return nullptr;
}

}  // namespace ep::vk
