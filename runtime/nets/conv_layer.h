// A 2D convolution layer loaded from a TensorSource: `<prefix>.weight` [O, I, kh, kw] and
// `<prefix>.bias` [O] (folded batch norm; absent = zero), packed for the conv2d shader.
#pragma once

#include <string>

#include "embodied/nets/tensor_source.h"
#include "embodied/nets/weight_store.h"
#include "embodied/ops/conv2d.h"

namespace ep::nets {

struct ConvLayer {
  ops::Conv2dShape shape;
  ops::Conv2dOptions options;
  vk::TensorId weights = vk::kNoTensor;
  vk::TensorId bias = vk::kNoTensor;

  uint64_t output_bytes() const { return ops::conv2d_output_bytes(shape); }
  Status record(vk::GraphBuilder& g, vk::View input, vk::View output, vk::View residual = {}) const;
};

// `shape` gives batch, input size, kernel, stride and padding; cin/cout are checked against
// the stored weight.
Expected<ConvLayer> load_conv_layer(vk::GraphBuilder& g, WeightStore& store, const TensorSource& src,
                                    const std::string& prefix, const ops::Conv2dShape& shape,
                                    ops::Activation act, bool residual);

}  // namespace ep::nets
