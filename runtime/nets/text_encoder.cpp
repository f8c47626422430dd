#include "embodied/nets/text_encoder.h"

#include <cmath>

#include "embodied/nets/attention.h"
#include "embodied/ops/embedding.h"
#include "embodied/ops/layer_norm.h"

namespace ep::nets {
namespace {

std::string layer_key(const TextEncoderSpec& s, uint32_t i, const char* rest) {
  return s.prefix + ".encoder.layer." + std::to_string(i) + "." + rest;
}

// weight then bias of a LayerNorm, one tensor.
Expected<vk::TensorId> load_norm(vk::GraphBuilder& g, WeightStore& store, const TensorSource& src, const std::string& prefix,
                                 uint32_t c) {
  const uint64_t shape[] = {c};
  EP_ASSIGN_OR_RETURN(HostTensor w, src.get_shaped(prefix + ".weight", shape));
  EP_ASSIGN_OR_RETURN(HostTensor b, src.get_shaped(prefix + ".bias", shape));
  std::vector<float> p(w.data);
  p.insert(p.end(), b.data.begin(), b.data.end());
  return store.add(g, prefix, std::move(p));
}

}  // namespace

Expected<TextEncoderSpec> infer_text_encoder_spec(const TensorSource& src, const std::string& prefix,
                                                  const std::string& projection) {
  TextEncoderSpec s;
  s.prefix = prefix;
  s.projection = projection;
  EP_ASSIGN_OR_RETURN(auto words, src.shape(prefix + ".embeddings.word_embeddings.weight"));
  EP_ASSIGN_OR_RETURN(auto pos, src.shape(prefix + ".embeddings.position_embeddings.weight"));
  if (words.size() != 2 || pos.size() != 2 || pos[1] != words[1]) {
    return Status(StatusCode::kInvalidArgument, "text encoder: embeddings must be [rows, H] with one H");
  }
  s.vocab = uint32_t(words[0]);
  s.hidden = uint32_t(words[1]);
  s.positions = uint32_t(pos[0]);
  while (src.has(layer_key(s, s.layers, "attention.self.query.weight"))) ++s.layers;
  if (!s.layers) return Status(StatusCode::kNotFound, "text encoder: no layers");
  EP_ASSIGN_OR_RETURN(auto inter, src.shape(layer_key(s, 0, "intermediate.dense.weight")));
  s.intermediate = uint32_t(inter[0]);
  EP_ASSIGN_OR_RETURN(auto proj, src.shape(projection + ".weight"));
  if (proj.size() != 2 || proj[1] != s.hidden) return Status(StatusCode::kInvalidArgument, "text_feat_map must be [D, H]");
  s.out_dims = uint32_t(proj[0]);
  return s;
}

Expected<TextEncoder> TextEncoder::load(vk::GraphBuilder& g, WeightStore& store, const TensorSource& src,
                                        const TextEncoderSpec& spec) {
  const uint32_t H = spec.hidden;
  if (!H || H % 4 || !spec.heads || H % spec.heads || (H / spec.heads) % 4 || spec.intermediate % 4 || spec.out_dims % 4) {
    return Status::error(StatusCode::kInvalidArgument,
                         "text encoder: hidden %u, %u heads, intermediate %u, output %u (multiples of 4 per head needed)",
                         H, spec.heads, spec.intermediate, spec.out_dims);
  }
  TextEncoder t;
  t.spec_ = spec;
  const uint64_t before = store.bytes();
  const std::string e = spec.prefix + ".embeddings.";
  {
    const uint64_t ws[] = {spec.vocab, H}, ps[] = {spec.positions, H};
    EP_ASSIGN_OR_RETURN(HostTensor w, src.get_shaped(e + "word_embeddings.weight", ws));
    t.words_ = spec.fp16 ? store.add_halves(g, e + "word_embeddings.weight", w.data)
                         : store.add(g, e + "word_embeddings.weight", std::move(w.data));
    EP_ASSIGN_OR_RETURN(HostTensor p, src.get_shaped(e + "position_embeddings.weight", ps));
    t.positions_ = store.add(g, e + "position_embeddings.weight", std::move(p.data));
    EP_ASSIGN_OR_RETURN(HostTensor ty, src.get(e + "token_type_embeddings.weight"));
    if (ty.shape.size() != 2 || ty.shape[1] != H) return Status(StatusCode::kInvalidArgument, "token_type_embeddings must be [T, H]");
    ty.data.resize(H);  // token type 0
    t.type_ = store.add(g, e + "token_type_embeddings.weight", std::move(ty.data));
    EP_ASSIGN_OR_RETURN(t.ln_emb_, load_norm(g, store, src, e + "LayerNorm", H));
  }
  for (uint32_t i = 0; i < spec.layers; ++i) {
    Layer L;
    // q, k, v stacked into one [3H][H] product.
    {
      std::vector<float> w, b;
      for (const char* n : {"query", "key", "value"}) {
        const std::string k = layer_key(spec, i, "attention.self.") + n;
        const uint64_t sw[] = {H, H}, sb[] = {H};
        EP_ASSIGN_OR_RETURN(HostTensor tw, src.get_shaped(k + ".weight", sw));
        EP_ASSIGN_OR_RETURN(HostTensor tb, src.get_shaped(k + ".bias", sb));
        w.insert(w.end(), tw.data.begin(), tw.data.end());
        b.insert(b.end(), tb.data.begin(), tb.data.end());
      }
      MapTensorSource qkv;
      qkv.put("qkv.weight", {3ull * H, H}, std::move(w));
      qkv.put("qkv.bias", {3ull * H}, std::move(b));
      LinearOptions o;
      o.fp16 = spec.fp16;
      EP_ASSIGN_OR_RETURN(L.qkv, load_linear(g, store, qkv, "qkv.weight", "qkv.bias", o));
    }
    LinearOptions res;
    res.residual = true;
    res.fp16 = spec.fp16;
    EP_ASSIGN_OR_RETURN(L.out, load_linear(g, store, src, layer_key(spec, i, "attention.output.dense.weight"),
                                           layer_key(spec, i, "attention.output.dense.bias"), res));
    LinearOptions gelu;
    gelu.act = ops::Activation::kGelu;
    gelu.fp16 = spec.fp16;
    EP_ASSIGN_OR_RETURN(L.inter, load_linear(g, store, src, layer_key(spec, i, "intermediate.dense.weight"),
                                             layer_key(spec, i, "intermediate.dense.bias"), gelu));
    EP_ASSIGN_OR_RETURN(L.ffn_out, load_linear(g, store, src, layer_key(spec, i, "output.dense.weight"),
                                               layer_key(spec, i, "output.dense.bias"), res));
    if (L.qkv.in() != H || L.out.out() != H || L.inter.out() != spec.intermediate || L.ffn_out.in() != spec.intermediate) {
      return Status::error(StatusCode::kInvalidArgument, "text encoder layer %u: unexpected widths", i);
    }
    EP_ASSIGN_OR_RETURN(L.ln1, load_norm(g, store, src, layer_key(spec, i, "attention.output.LayerNorm"), H));
    EP_ASSIGN_OR_RETURN(L.ln2, load_norm(g, store, src, layer_key(spec, i, "output.LayerNorm"), H));
    t.layers_.push_back(std::move(L));
  }
  LinearOptions po;
  po.fp16 = spec.fp16;
  EP_ASSIGN_OR_RETURN(t.projection_, load_linear(g, store, src, spec.projection + ".weight", spec.projection + ".bias", po));
  t.weight_bytes_ = store.bytes() - before;
  return t;
}

Status TextEncoder::record(vk::GraphBuilder& g, uint32_t rows, vk::View ids, vk::View mask, vk::View features,
                           vk::View hidden) const {
  const TextEncoderSpec& s = spec_;
  const uint32_t H = s.hidden, d = H / s.heads;
  if (!rows || rows % 4) return Status::error(StatusCode::kInvalidArgument, "text encoder: %u rows (a multiple of 4)", rows);
  auto act = [&](const char* name, uint64_t floats) -> vk::View {
    return g.tensor(name, floats * 4, vk::MemoryCategory::kActivations);
  };
  vk::View x = hidden.valid() ? hidden : act("text hidden", uint64_t(rows) * H);
  vk::View a = act("text attention out", uint64_t(rows) * H);
  vk::View qkv = act("text qkv", uint64_t(rows) * 3 * H);
  vk::View ctx = act("text context", uint64_t(rows) * H);
  vk::View inter = act("text intermediate", uint64_t(rows) * s.intermediate);

  ops::EmbeddingParams ep{rows, H, s.vocab, s.positions, s.fp16};
  EP_RETURN_IF_ERROR(ops::record_embedding(g, ep, ids, words_, positions_, type_, x));
  ops::LayerNormParams ln{rows, H, 0, s.eps};
  EP_RETURN_IF_ERROR(ops::record_layer_norm(g, ln, x, ln_emb_, x));
  AttentionShape at;
  at.queries = at.keys = rows;
  at.heads = s.heads;
  at.head_dim = d;
  at.ldq = at.ldk = at.ldv = 3 * H;
  at.ldo = H;
  at.scale = 1.f / std::sqrt(float(d));
  for (const Layer& L : layers_) {
    EP_RETURN_IF_ERROR(L.qkv.record(g, rows, x, qkv));
    EP_RETURN_IF_ERROR(record_attention(g, at, qkv, qkv.at(uint64_t(H) * 4), qkv.at(uint64_t(2 * H) * 4), mask, ctx));
    EP_RETURN_IF_ERROR(L.out.record(g, rows, ctx, a, x));
    EP_RETURN_IF_ERROR(ops::record_layer_norm(g, ln, a, L.ln1, a));
    EP_RETURN_IF_ERROR(L.inter.record(g, rows, a, inter));
    EP_RETURN_IF_ERROR(L.ffn_out.record(g, rows, inter, x, a));
    EP_RETURN_IF_ERROR(ops::record_layer_norm(g, ln, x, L.ln2, x));
  }
  return projection_.record(g, rows, x, features);
}

}  // namespace ep::nets
