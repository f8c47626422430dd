#include "embodied/vk/kernel_profile.h"

#include <string>

#include "embodied/vk/context.h"

namespace ep::vk {
namespace {

enum class Feature { kShared, kSubgroup, kFp16, kCoopmat, kNone };

Feature feature_named(std::string_view t) {
  if (t == "shared") return Feature::kShared;
  if (t == "subgroup") return Feature::kSubgroup;
  if (t == "fp16") return Feature::kFp16;
  if (t == "coopmat") return Feature::kCoopmat;
  return Feature::kNone;
}

bool* flag(KernelProfile& p, Feature f) {
  switch (f) {
    case Feature::kShared: return &p.shared_tiles;
    case Feature::kSubgroup: return &p.subgroup_reductions;
    case Feature::kFp16: return &p.fp16_arithmetic;
    case Feature::kCoopmat: return &p.cooperative_matrix;
    default: return nullptr;
  }
}

KernelProfile gpu_profile(const DeviceFeatures& f) {
  KernelProfile p;
  p.name = "gpu";
  p.shared_tiles = true;
  p.subgroup_reductions = f.subgroup_arithmetic;
  return p;
}

}  // namespace

KernelProfile default_kernel_profile(bool cpu_device, const DeviceFeatures& f) {
  if (cpu_device) return KernelProfile{};
  KernelProfile p = gpu_profile(f);
  // Every GPU that exposes shaderFloat16 runs half FMAs at least as fast as single ones (packed
  // or double rate); CPU drivers emulate them.
  p.fp16_arithmetic = f.float16;
  p.cooperative_matrix = f.cooperative_matrix;
  p.name = describe(p);
  return p;
}

Expected<KernelProfile> parse_kernel_profile(std::string_view text, const KernelProfile& device_choice,
                                             const DeviceFeatures& f) {
  size_t end = text.find_first_of("+-");
  const std::string_view base = text.substr(0, end);
  KernelProfile p;
  if (base == "auto" || base.empty()) {
    p = device_choice;
  } else if (base == "gpu") {
    p = gpu_profile(f);
  } else if (base != "cpu") {
    return Status::error(StatusCode::kInvalidArgument,
                         "EP_KERNEL_PROFILE: unknown profile '%.*s' (expected cpu, gpu or auto)", int(base.size()),
                         base.data());
  }
  while (end != std::string_view::npos) {
    const bool on = text[end] == '+';
    const size_t next = text.find_first_of("+-", end + 1);
    const std::string_view token = text.substr(end + 1, next == std::string_view::npos ? next : next - end - 1);
    bool* b = flag(p, feature_named(token));
    if (!b) {
      return Status::error(StatusCode::kInvalidArgument,
                           "EP_KERNEL_PROFILE: unknown feature '%.*s' (expected shared, subgroup, fp16 or coopmat)",
                           int(token.size()), token.data());
    }
    *b = on;
    end = next;
  }
  const char* missing = p.subgroup_reductions && !f.subgroup_arithmetic ? "subgroup arithmetic"
                        : p.fp16_arithmetic && !f.float16             ? "shaderFloat16"
                        : p.cooperative_matrix && !f.cooperative_matrix ? "VK_KHR_cooperative_matrix"
                                                                         : nullptr;
  if (missing) {
    return Status::error(StatusCode::kUnsupported, "EP_KERNEL_PROFILE '%.*s' needs %s, which this device lacks",
                         int(text.size()), text.data(), missing);
  }
  p.forced = true;
  p.name = describe(p);
  return p;
}

std::string describe(const KernelProfile& p) {
  const bool gpu_base = p.shared_tiles;
  std::string s = gpu_base ? "gpu" : "cpu";
  if (gpu_base && !p.subgroup_reductions) s += "-subgroup";
  if (!gpu_base && p.subgroup_reductions) s += "+subgroup";
  if (p.fp16_arithmetic) s += "+fp16";
  if (p.cooperative_matrix) s += "+coopmat";
  return s;
}

}  // namespace ep::vk
