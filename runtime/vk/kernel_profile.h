// KernelProfile: which family of shader variants the ops record on this device.
//
// Chosen once, when the Context is created, from the device's properties: a CPU driver
// (lavapipe) gets the variants tuned for it (texel gathers, subgroup-shuffled weights, register
// tiles: docs/lavapipe-performance.md); a GPU gets workgroup tiles staged in shared memory and
// subgroup reductions, fp16 arithmetic where the device has shaderFloat16, and cooperative
// matrices where it has VK_KHR_cooperative_matrix. Each op reads the profile when it records
// and picks its variant from it (and from the shape); an op's options can still force a variant
// (the parity tests run every one).
//
// EP_KERNEL_PROFILE overrides the choice for the whole process, so the GPU variants run on
// lavapipe in CI: a base profile, then optional +feature / -feature tokens:
//   EP_KERNEL_PROFILE=cpu | gpu | auto      (auto: the device's own choice)
//   EP_KERNEL_PROFILE=gpu+fp16              (gpu, with fp16 arithmetic)
//   EP_KERNEL_PROFILE=auto-subgroup         (the device's choice without subgroup reductions)
// Features: shared (shared-memory tiles), subgroup (subgroup reductions), fp16 (fp16
// arithmetic), coopmat (cooperative matrices). A forced feature the device cannot run is an
// error at start-up, not a silent fallback.
#pragma once

#include <string>
#include <string_view>

#include "embodied/core/status.h"

namespace ep::vk {

struct DeviceFeatures;

struct KernelProfile {
  std::string name = "cpu";           // as printed by the benchmarks and logs
  bool shared_tiles = false;          // GEMM-like ops stage operand tiles in shared memory
  bool subgroup_reductions = false;   // row reductions use subgroupAdd / subgroupMax
  bool fp16_arithmetic = false;       // ops that allow it multiply in fp16 (fp32 accumulation)
  bool cooperative_matrix = false;    // GEMM tiles on VK_KHR_cooperative_matrix
  bool forced = false;                // set by EP_KERNEL_PROFILE
};

// The device's own choice: `cpu_device` (VK_PHYSICAL_DEVICE_TYPE_CPU) or a GPU with `f`.
KernelProfile default_kernel_profile(bool cpu_device, const DeviceFeatures& f);

// Applies an EP_KERNEL_PROFILE string (grammar above) to the device's choice; an unknown token
// or a feature the device lacks is kInvalidArgument / kUnsupported, naming it.
Expected<KernelProfile> parse_kernel_profile(std::string_view text, const KernelProfile& device_choice,
                                             const DeviceFeatures& f);

// "cpu", "gpu+fp16", ...: the features spelled out for logs.
std::string describe(const KernelProfile& p);

}  // namespace ep::vk
