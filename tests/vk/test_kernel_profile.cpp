#include <gtest/gtest.h>

#include "embodied/vk/context.h"
#include "embodied/vk/kernel_profile.h"

namespace ep::vk {
namespace {

DeviceFeatures gpu_features() {
  DeviceFeatures f;
  f.subgroup_shuffle = f.subgroup_arithmetic = true;
  f.float16 = f.storage16 = true;
  f.subgroup_size = 32;
  return f;
}

TEST(KernelProfile, DeviceChoice) {
  const DeviceFeatures f = gpu_features();
  const KernelProfile cpu = default_kernel_profile(true, f);
  EXPECT_FALSE(cpu.shared_tiles || cpu.subgroup_reductions || cpu.fp16_arithmetic || cpu.cooperative_matrix);
  EXPECT_EQ(cpu.name, "cpu");
  const KernelProfile gpu = default_kernel_profile(false, f);
  EXPECT_TRUE(gpu.shared_tiles && gpu.subgroup_reductions && gpu.fp16_arithmetic);
  EXPECT_FALSE(gpu.cooperative_matrix);
  EXPECT_EQ(gpu.name, "gpu+fp16");
  DeviceFeatures plain = f;
  plain.float16 = plain.subgroup_arithmetic = false;
  EXPECT_EQ(default_kernel_profile(false, plain).name, "gpu-subgroup");
}

TEST(KernelProfile, ForcedByName) {
  const DeviceFeatures f = gpu_features();
  const KernelProfile cpu = default_kernel_profile(true, f);
  auto gpu = parse_kernel_profile("gpu", cpu, f);
  ASSERT_TRUE(gpu.has_value()) << gpu.status().message();
  EXPECT_TRUE(gpu->forced && gpu->shared_tiles && gpu->subgroup_reductions && !gpu->fp16_arithmetic);
  EXPECT_EQ(gpu->name, "gpu");
  auto fp16 = parse_kernel_profile("gpu+fp16", cpu, f);
  ASSERT_TRUE(fp16.has_value());
  EXPECT_TRUE(fp16->fp16_arithmetic);
  auto fewer = parse_kernel_profile("auto+subgroup-subgroup+fp16", cpu, f);
  ASSERT_TRUE(fewer.has_value());
  EXPECT_FALSE(fewer->subgroup_reductions || fewer->shared_tiles);
  EXPECT_TRUE(fewer->fp16_arithmetic);
  auto back = parse_kernel_profile("cpu", default_kernel_profile(false, f), f);
  ASSERT_TRUE(back.has_value());
  EXPECT_FALSE(back->shared_tiles || back->fp16_arithmetic);
}

TEST(KernelProfile, RefusesUnknownAndMissing) {
  DeviceFeatures f = gpu_features();
  const KernelProfile cpu = default_kernel_profile(true, f);
  EXPECT_EQ(parse_kernel_profile("fast", cpu, f).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(parse_kernel_profile("gpu+turbo", cpu, f).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(parse_kernel_profile("gpu+coopmat", cpu, f).status().code(), StatusCode::kUnsupported);
  f.float16 = false;
  EXPECT_EQ(parse_kernel_profile("cpu+fp16", cpu, f).status().code(), StatusCode::kUnsupported);
}

}  // namespace
}  // namespace ep::vk
