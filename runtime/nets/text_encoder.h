// RoBERTa (transformers RobertaModel at inference) on the device, followed by the grounding
// model's text projection (text_feat_map): token ids in, [rows][D] text features out.
//
//   embeddings: (word[id] + token_type[0]) + position[pid] -> LayerNorm, where the position ids
//               count real tokens from pad + 1 (ops::roberta_position_ids);
//   12 post-norm layers: QKV projection (one [3H][H] product), per-head scaled scores + key
//               mask -> softmax -> context, output projection + residual -> LayerNorm, GELU
//               feed-forward + residual -> LayerNorm;
//   text_feat_map: Linear(H -> D) with bias (no normalisation).
//
// Weights are loaded once; record() adds the whole encoder for a fixed number of rows (one
// prompt-length bucket: the prompt's ids padded with <pad>, padded keys masked with -inf, so the
// real tokens' results equal the unpadded computation), and can be called for several buckets
// sharing the weights. With `fp16` the matmul weights and the word table are stored as IEEE
// halves (half the 0.5 GB of roberta-base; arithmetic stays fp32).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "embodied/nets/linear_layer.h"
#include "embodied/nets/tensor_source.h"
#include "embodied/nets/weight_store.h"

namespace ep::nets {

struct TextEncoderSpec {
  std::string prefix = "text_encoder";
  std::string projection = "text_feat_map";
  uint32_t vocab = 0, positions = 0, hidden = 0, layers = 0, intermediate = 0, out_dims = 0;
  uint32_t heads = 12;
  float eps = 1e-5f;
  uint32_t pad_id = 1;
  bool fp16 = false;
};

// Widths and the layer count from the tensors; heads, eps and fp16 are the caller's.
Expected<TextEncoderSpec> infer_text_encoder_spec(const TensorSource& src, const std::string& prefix = "text_encoder",
                                                  const std::string& projection = "text_feat_map");

class TextEncoder {
 public:
  static Expected<TextEncoder> load(vk::GraphBuilder& g, WeightStore& store, const TensorSource& src,
                                    const TextEncoderSpec& spec);

  // For `rows` tokens (a multiple of 4): `ids` holds [rows] token ids then [rows] position ids
  // (uint32), `mask` [rows] additive floats (0 real, -inf padding); writes `features`
  // [rows][out_dims] and, when valid, the last hidden state `hidden` [rows][hidden].
  Status record(vk::GraphBuilder& g, uint32_t rows, vk::View ids, vk::View mask, vk::View features,
                vk::View hidden = {}) const;

  const TextEncoderSpec& spec() const { return spec_; }
  uint64_t weight_bytes() const { return weight_bytes_; }

 private:
  struct Layer {
    LinearLayer qkv, out, inter, ffn_out;
    vk::TensorId ln1 = vk::kNoTensor, ln2 = vk::kNoTensor;  // weight then bias
  };
  TextEncoderSpec spec_;
  vk::TensorId words_ = vk::kNoTensor, positions_ = vk::kNoTensor, type_ = vk::kNoTensor, ln_emb_ = vk::kNoTensor;
  std::vector<Layer> layers_;
  LinearLayer projection_;
  uint64_t weight_bytes_ = 0;
};

}  // namespace ep::nets
