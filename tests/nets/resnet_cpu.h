// A plain NCHW CPU forward pass of the ResNet-50 structure (and the FPN P2 path) from the same
// TensorSource, built from the op references: the parity oracle for nets::ResNet on the device.
#pragma once

#include <array>
#include <vector>

#include "embodied/nets/resnet.h"
#include "embodied/nets/tensor_source.h"

namespace ep::test {

struct CpuMap {
  uint32_t c = 0, h = 0, w = 0;
  std::vector<float> data;  // NCHW, batch 1
};

std::array<CpuMap, 4> resnet_cpu(const nets::TensorSource& src, const nets::ResNetSpec& spec, const CpuMap& image);
CpuMap fpn_p2_cpu(const nets::TensorSource& src, const std::array<CpuMap, 4>& levels, const char* prefix = "neck");

// Random weights in the official key layout, already folded (weights and biases).
void add_random_resnet(nets::MapTensorSource& src, const nets::ResNetSpec& spec, uint32_t seed);
void add_random_fpn(nets::MapTensorSource& src, const nets::ResNetSpec& spec, uint32_t channels, uint32_t seed);

}  // namespace ep::test
