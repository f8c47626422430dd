// A small SPIR-V reader for what pipeline creation must check: the descriptor bindings of set
// 0, the push-constant block size, the workgroup size and the specialization constant ids.
// It reads untrusted words defensively: malformed input is a Status, never a crash.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "embodied/core/status.h"

namespace ep::vk {

// kUniformTexelBuffer: a samplerBuffer read with texelFetch (vec4 texels, R32G32B32A32_SFLOAT
// views): on lavapipe a texel fetch is a vector gather, cheaper than per-lane buffer loads.
// kUniformTexelBufferUint: a usamplerBuffer (uvec4 texels, R32G32B32A32_UINT views), for packed
// data such as halves. kStorageTexelBuffer: an rgba32f imageBuffer (imageStore of vec4 texels):
// writes whose place is chosen on the device within one view larger than a storage binding may
// span (ops/view_fusion's window store).
enum class DescriptorKind : uint8_t {
  kNone = 0, kStorageBuffer, kUniformBuffer, kUniformTexelBuffer, kUniformTexelBufferUint, kStorageTexelBuffer
};
inline bool is_texel(DescriptorKind k) {
  return k == DescriptorKind::kUniformTexelBuffer || k == DescriptorKind::kUniformTexelBufferUint ||
         k == DescriptorKind::kStorageTexelBuffer;
}

struct ShaderInterface {
  static constexpr uint32_t kMaxBindings = 16;
  static constexpr uint32_t kMaxSpecConstants = 16;
  DescriptorKind bindings[kMaxBindings] = {};
  uint32_t binding_count = 0;        // highest binding + 1
  uint32_t push_constant_bytes = 0;  // 0 when the shader has no push-constant block
  uint32_t local_size[3] = {1, 1, 1};
  uint32_t spec_constant_ids[kMaxSpecConstants] = {};
  uint32_t spec_constant_count = 0;
  bool local_size_from_spec = false;  // local_size_x_id etc. (then local_size holds defaults)
};

Expected<ShaderInterface> reflect_spirv(std::span<const uint32_t> words);

}  // namespace ep::vk
