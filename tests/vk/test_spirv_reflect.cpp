#include <gtest/gtest.h>

#include <vector>

#include "embodied/vk/shader_blob.h"
#include "embodied/vk/spirv_reflect.h"

namespace ep::vk {
namespace {

TEST(SpirvReflect, ReadsTheElementwiseInterface) {
  const ShaderBlob* b = find_shader("elementwise");
  ASSERT_NE(b, nullptr);
  auto iface = reflect_spirv({b->words, b->word_count});
  ASSERT_TRUE(iface.has_value()) << iface.status().message();
  EXPECT_EQ(iface->binding_count, 3u);
  EXPECT_EQ(iface->push_constant_bytes, 8u);
  EXPECT_EQ(iface->local_size[0], 64u);
  EXPECT_EQ(iface->spec_constant_count, 2u);
  for (uint32_t i = 0; i < 3; ++i) EXPECT_EQ(iface->bindings[i], DescriptorKind::kStorageBuffer);
}

// samplerBuffer and usamplerBuffer bindings are texel buffers of vec4 and uvec4 texels.
TEST(SpirvReflect, TellsFloatFromUintTexelBuffers) {
  const ShaderBlob* b = find_shader("winograd3d_gemm_nt2_mo4_f16w");
  ASSERT_NE(b, nullptr);
  auto iface = reflect_spirv({b->words, b->word_count});
  ASSERT_TRUE(iface.has_value()) << iface.status().message();
  EXPECT_EQ(iface->binding_count, 3u);
  EXPECT_EQ(iface->bindings[0], DescriptorKind::kUniformTexelBuffer);
  EXPECT_EQ(iface->bindings[1], DescriptorKind::kUniformTexelBufferUint);
  EXPECT_EQ(iface->bindings[2], DescriptorKind::kStorageBuffer);
  const ShaderBlob* f32 = find_shader("winograd3d_gemm_nt2_mo4");
  ASSERT_NE(f32, nullptr);
  auto i32 = reflect_spirv({f32->words, f32->word_count});
  ASSERT_TRUE(i32.has_value());
  EXPECT_EQ(i32->bindings[1], DescriptorKind::kUniformTexelBuffer);
}

TEST(SpirvReflect, EveryEmbeddedShaderReflects) {
  for (const ShaderBlob* b : shaders::all_shaders()) {
    auto iface = reflect_spirv({b->words, b->word_count});
    EXPECT_TRUE(iface.has_value()) << b->name << ": " << iface.status().message();
  }
}

TEST(SpirvReflect, RejectsTruncatedAndCorruptModules) {
  const ShaderBlob* b = find_shader("elementwise");
  ASSERT_NE(b, nullptr);
  std::vector<uint32_t> w(b->words, b->words + b->word_count);
  EXPECT_FALSE(reflect_spirv(std::span<const uint32_t>(w.data(), 3)).has_value());
  for (size_t cut = 5; cut < w.size(); cut += 7) {
    // Cutting mid-module must never crash; it may or may not still parse.
    (void)reflect_spirv(std::span<const uint32_t>(w.data(), cut));
  }
  w[0] = 0xdeadbeef;
  EXPECT_EQ(reflect_spirv(w).status().code(), StatusCode::kCorruptData);
  std::vector<uint32_t> bad = {0x07230203u, 0x10300, 0, 100, 0, (100u << 16) | 71u};
  EXPECT_EQ(reflect_spirv(bad).status().code(), StatusCode::kCorruptData);
}

}  // namespace
}  // namespace ep::vk
