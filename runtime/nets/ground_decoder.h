// EmbodiedScan's grounding decoder on the device (SparseFeatureFusionTransformerDecoder with
// the GroundingHead's shared prediction layers), after the text encoder:
//
// Per scene state (record_scene; independent of the prompt, cached in state tensors):
//   key_pos = MLP(xyz of each visual token)              (decoder.cross_posembed)
//   K_l = (tokens + key_pos) Wk_l + bk_l, V_l = tokens Wv_l + bv_l   for each layer's visual
//   cross-attention.
// Per prompt (record_prompt, for a text length bucket):
//   query selection: logits = tokens . text^T / sqrt(D) + b; the `queries` rows with the highest
//     max over real text positions (ties to the lower row), ordered by that score as the official
//     top-k returns them (the order matters through mmcv's fallback below);
//   initial box = decode(seed, reg(content)); per layer: query_pos = MLP(box); post-norm
//     self-attention (q + pos as queries and keys), text cross-attention (text keys get
//     query_pos when the text has exactly as many rows as there are queries: mmcv's fallback),
//     visual cross-attention (cached K, V), FFN; box = decode(seed, reg(q)) from the fixed seed;
//   scores: max over real text positions of LayerNorm(q) . text^T / sqrt(D) + b (logits; the
//     host applies the sigmoid).
//
// Visual tokens live in a fixed-capacity tensor whose invalid rows are masked: `visual_mask`
// (additive, 0 or -inf per row) is written by the owner after each scene update. Invalid rows
// are never selected as queries unless fewer valid rows than queries exist; those queries are
// masked out of the self-attention and their scores are -inf.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "embodied/nets/linear_layer.h"
#include "embodied/nets/sparse_tensor.h"
#include "embodied/nets/tensor_source.h"
#include "embodied/nets/weight_store.h"

namespace ep::nets {

struct GroundDecoderSpec {
  uint32_t dims = 256, heads = 8, ffn = 2048, layers = 6, reg_outs = 9;
  uint32_t queries = 256;
  uint32_t tokens = 0;  // visual token capacity
  float eps = 1e-5f;
  float voxel_size = 0.01f;
  float min_size = 0.02f;
  bool fp16 = false;    // matmul weights as IEEE halves
  bool debug = false;   // keep every layer's queries and boxes (debug_query / debug_boxes)
};

// dims, ffn, layers and reg_outs from the tensors; heads, queries, tokens and the rest are the caller's.
Expected<GroundDecoderSpec> infer_ground_decoder_spec(const TensorSource& src);

// What one prompt's run leaves for the host (staging tensors shared by every bucket).
struct GroundOutputs {
  vk::TensorId boxes = vk::kNoTensor;   // [queries][12]: centre, size, Euler, 3 zeros
  vk::TensorId scores = vk::kNoTensor;  // [queries] logits (-inf: no query)
  vk::TensorId source = vk::kNoTensor;  // [queries] uint: the query's visual token row
  uint32_t selected_index = 0;          // counts[] slot: queries selected
};

class GroundDecoder {
 public:
  static Expected<GroundDecoder> load(vk::GraphBuilder& g, WeightStore& store, const TensorSource& src,
                                      const GroundDecoderSpec& spec, CountSlots& counts);

  // Per scene: tokens feats [tokens][dims], coords ivec4 [tokens].
  Status record_scene(vk::GraphBuilder& g, vk::View feats, vk::View coords);
  // Per prompt: text [text_rows][dims] features, text_mask [text_rows] additive; visual_mask
  // [tokens] additive. key_pos_quirk: add the queries' positions to the text keys (the text
  // has exactly `queries` real rows).
  Status record_prompt(vk::GraphBuilder& g, uint32_t text_rows, vk::View text, vk::View text_mask, vk::View visual_mask,
                       bool key_pos_quirk, vk::View counts);

  const GroundDecoderSpec& spec() const { return spec_; }
  const GroundOutputs& outputs() const { return outputs_; }
  uint32_t queries() const { return q_; }
  vk::TensorId key_pos() const { return key_pos_; }
  // debug: per layer [queries][dims] (before the final LayerNorm) and [queries][12]; the
  // selection scores [tokens] and the initial boxes.
  const std::vector<vk::TensorId>& debug_query() const { return debug_query_; }
  const std::vector<vk::TensorId>& debug_boxes() const { return debug_boxes_; }
  vk::TensorId debug_enc_scores() const { return debug_enc_; }
  vk::TensorId debug_init_boxes() const { return debug_init_; }
  uint64_t weight_bytes() const { return weight_bytes_; }
  uint64_t cache_bytes() const;

 private:
  struct Attention {
    LinearLayer qk, q, k, v, kv, out;  // slices of in_proj_weight; out with the residual
  };
  struct Layer {
    Attention self_attn, text_attn, visual_attn;
    LinearLayer ffn0, ffn1;
    std::array<vk::TensorId, 4> norms{};
    vk::TensorId visual_k = vk::kNoTensor, visual_v = vk::kNoTensor;  // per-scene caches
  };
  struct Mlp {
    LinearLayer a, b;  // relu(x A^T + a) B^T + b
  };
  Status record_mlp(vk::GraphBuilder& g, const Mlp& m, uint32_t rows, vk::View in, vk::View out);
  Status record_regression(vk::GraphBuilder& g, vk::View q, vk::View seeds, vk::View boxes);

  GroundDecoderSpec spec_;
  uint32_t q_ = 0;
  std::vector<Layer> layers_;
  Mlp self_pos_, cross_pos_;
  LinearLayer reg0_, reg2_, reg4_;
  vk::TensorId final_norm_ = vk::kNoTensor;
  float cls_bias_ = 0.f;
  vk::TensorId key_pos_ = vk::kNoTensor, token_coords_ = vk::kNoTensor, token_feats_ = vk::kNoTensor;
  vk::View feats_, coords_;
  GroundOutputs outputs_;
  uint32_t token_count_ = 0, kept_total_ = 0, equal_total_ = 0;
  std::vector<vk::TensorId> debug_query_, debug_boxes_;
  vk::TensorId debug_enc_ = vk::kNoTensor, debug_init_ = vk::kNoTensor;
  uint64_t weight_bytes_ = 0;
};

}  // namespace ep::nets
