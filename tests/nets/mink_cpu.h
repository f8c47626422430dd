// CPU composition of MinkResNet-34 from the op references (sets, kernel maps, sparse conv,
// instance norm, max pool): the parity oracle for nets::MinkResNet on the device.
#pragma once

#include <array>
#include <vector>

#include "embodied/nets/mink_resnet.h"
#include "embodied/nets/tensor_source.h"
#include "embodied/ops/kernel_map.h"

namespace ep::test {

struct CpuSparse {
  std::vector<ops::Coord> coords;
  std::vector<float> feats;  // [rows][C]
  uint32_t channels = 0;
  int32_t stride = 1;
};

std::array<CpuSparse, 4> mink_resnet_cpu(const nets::TensorSource& src, const nets::MinkResNetSpec& spec,
                                         const CpuSparse& input);

void add_random_mink_resnet(nets::MapTensorSource& src, const nets::MinkResNetSpec& spec, uint32_t seed);

}  // namespace ep::test
