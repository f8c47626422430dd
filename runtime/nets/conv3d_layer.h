// A 3D convolution layer loaded from a TensorSource: `<prefix>.weight` (Conv3d [O][I][k][k][k] or
// ConvTranspose3d [I][O][2][2][2]) and `<prefix>.bias` [O] (folded batch norm; absent = zero).
// Stride-1 3x3x3 convolutions take the Winograd path (ops/winograd3d) and stride-2 and k2 s2
// transposed ones the implicit GEMM (ops/conv3d_gemm) where the device allows it and
// options.winograd is set;
// everything else the direct one (ops/conv3d). Weights may be
// stored as halves; every kernel larger than one binding is split into chunks of output
// channels, each chunk its own weights tensor, packed chunk by chunk.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "embodied/nets/tensor_source.h"
#include "embodied/nets/weight_store.h"
#include "embodied/ops/conv3d.h"
#include "embodied/ops/conv3d_gemm.h"
#include "embodied/ops/winograd3d.h"

namespace ep::nets {

struct Conv3dLayer {
  ops::Conv3dShape shape;
  ops::Conv3dOptions options;
  std::optional<ops::Winograd3dPlan> winograd;  // set: the weights are its transformed chunks
  std::optional<ops::Winograd3dPlan> gemm;      // set: the strided or transposed GEMM form's packed chunks
  ops::Conv3dChunks chunks;
  std::vector<vk::TensorId> weights;  // one per chunk
  vk::TensorId bias = vk::kNoTensor;
  uint64_t bias_bytes = 0;            // the packed bias

  uint64_t output_bytes() const { return ops::conv3d_output_bytes(shape); }
  uint64_t weight_bytes() const;  // kernel chunks and bias, as stored
  Status record(vk::GraphBuilder& g, vk::View input, vk::View output, vk::View residual = {}) const {
    return record_as(g, options.residual, input, output, residual);
  }
  // The same layer with another residual mode (kNone: the convolution alone, for dumps).
  Status record_as(vk::GraphBuilder& g, ops::Residual residual_mode, vk::View input, vk::View output,
                   vk::View residual = {}) const;
};

// `shape` gives sizes, kernel, stride, padding and cin/cout (checked against the stored weight).
// A plan-only store declares the chunks without reading the weights.
Expected<Conv3dLayer> load_conv3d_layer(vk::GraphBuilder& g, WeightStore& store, const TensorSource& src,
                                        const std::string& prefix, const ops::Conv3dShape& shape,
                                        const ops::Conv3dOptions& options);

}  // namespace ep::nets
