// mmdet ResNet-50 (pytorch style: stride on the 3x3 conv) with frozen batch norm folded, and the
// mmdet FPN path to P2 that the occupancy model uses.
//
// Input: one or a batch of images in the C4 layout [N][1][H][W][4] (normalised RGB + 0).
// Outputs: the four stage maps at strides 4/8/16/32 (4P channels each), C4, or P2 (stride 4).
// Widths and depths are read from the weight shapes, so base 16 (detection, grounding), full
// width (occupancy) and reduced test widths use the same code.
#pragma once

#include <array>
#include <string>
#include <utility>
#include <vector>

#include "embodied/nets/conv_layer.h"
#include "embodied/nets/tensor_source.h"
#include "embodied/nets/weight_store.h"
#include "embodied/ops/max_pool2d.h"

namespace ep::nets {

struct ResNetSpec {
  std::string prefix = "backbone";
  uint32_t stem_channels = 16;
  std::array<uint32_t, 4> planes = {16, 32, 64, 128};
  std::array<uint32_t, 4> blocks = {3, 4, 6, 3};
  uint32_t batch = 1, height = 480, width = 480;
};

// Stem width, planes and block counts from the tensors under `prefix`.
Expected<ResNetSpec> infer_resnet_spec(const TensorSource& src, const std::string& prefix = "backbone");

struct FeatureMap {
  vk::View view;
  uint32_t batch = 1, channels = 0, height = 0, width = 0;
  uint64_t bytes() const { return uint64_t(batch) * ((channels + 3) / 4) * height * width * 16; }
};

class ResNet {
 public:
  // Loads and packs every layer (start-up).
  static Expected<ResNet> load(vk::GraphBuilder& g, WeightStore& store, const TensorSource& src, const ResNetSpec& spec);

  // The shapes of the four outputs (views unset).
  std::array<FeatureMap, 4> output_shapes() const;
  uint64_t input_bytes() const { return uint64_t(spec_.batch) * spec_.height * spec_.width * 16; }

  // Records the forward pass. Each output lands in `outputs[i].view` when that view is valid,
  // else in a new activation tensor; the maps actually used are returned.
  Expected<std::array<FeatureMap, 4>> record(vk::GraphBuilder& g, vk::View input,
                                             std::array<vk::View, 4> outputs = {}) const;

  const ResNetSpec& spec() const { return spec_; }
  double macs() const;  // multiply-accumulates per forward pass (for GFLOP/s figures)

  // Benchmarks: record() begins a timed stage per block ("stem", "layer1.0", ...: the names of
  // the reference's hooks) and block_macs() gives the multiply-accumulates of each.
  void set_block_stages(bool on) { block_stages_ = on; }
  std::vector<std::pair<std::string, double>> block_macs() const;

 private:
  struct Bottleneck {
    ConvLayer conv1, conv2, conv3;
    bool has_downsample = false;
    ConvLayer downsample;
  };
  ResNetSpec spec_;
  ConvLayer stem_;
  ops::MaxPool2dParams pool_;
  std::vector<Bottleneck> blocks_[4];
  bool block_stages_ = false;
};

// mmdet FPN restricted to what P2 needs: the four laterals, the top-down path and fpn_convs.0.
class FpnP2 {
 public:
  static Expected<FpnP2> load(vk::GraphBuilder& g, WeightStore& store, const TensorSource& src,
                              const std::array<FeatureMap, 4>& inputs, const std::string& prefix = "neck");
  FeatureMap output_shape() const;
  Expected<FeatureMap> record(vk::GraphBuilder& g, const std::array<FeatureMap, 4>& inputs, vk::View output = {}) const;
  double macs() const;

 private:
  ConvLayer lateral_[4];
  ConvLayer output_conv_;
  uint32_t channels_ = 0;
};

}  // namespace ep::nets
