// A linear layer (nn.Linear [out, in], or a k=1 Conv1d [out, in, 1]) loaded from a TensorSource
// for ops/matmul: weight rows optionally a slice (the q/k/v parts of an attention's stacked
// in_proj_weight), input and output widths zero-padded to multiples of 4, the weights stored as
// fp32 or IEEE halves.
#pragma once

#include <string>

#include "embodied/nets/tensor_source.h"
#include "embodied/nets/weight_store.h"
#include "embodied/ops/matmul.h"

namespace ep::nets {

struct LinearLayer {
  ops::MatmulParams params;  // k, n, layout, activation, bias, fp16; m and strides set per record
  vk::TensorId weights = vk::kNoTensor, bias = vk::kNoTensor;
  uint32_t in() const { return params.k; }
  uint32_t out() const { return params.n; }
  // out[m][n] = act(a[m][k] W^T + b) (+ residual); row strides in floats (0 = packed).
  Status record(vk::GraphBuilder& g, uint32_t m, vk::View a, vk::View out, vk::View residual = {}, uint32_t lda = 0,
                uint32_t ldo = 0, uint32_t ldr = 0) const;
};

struct LinearOptions {
  uint32_t first_row = 0, rows = 0;  // a slice of the weight's rows (rows 0 = all)
  uint32_t k_pad = 0, n_pad = 0;     // padded widths (0 = the stored ones, which must be multiples of 4)
  ops::Activation act = ops::Activation::kNone;
  bool residual = false;
  bool fp16 = false;
};

// `weight_key` [out, in] or [out, in, 1]; `bias_key` [out] (sliced alike), or empty for none.
Expected<LinearLayer> load_linear(vk::GraphBuilder& g, WeightStore& store, const TensorSource& src,
                                  const std::string& weight_key, const std::string& bias_key, const LinearOptions& o);

}  // namespace ep::nets
