#include "embodied/nets/ground_decoder.h"

#include <cmath>

#include "embodied/nets/attention.h"
#include "embodied/ops/compact_rows.h"
#include "embodied/ops/elementwise.h"
#include "embodied/ops/ground_boxes.h"
#include "embodied/ops/layer_norm.h"
#include "embodied/ops/prefix_scan.h"
#include "embodied/ops/row_max.h"
#include "embodied/ops/topk_select.h"

namespace ep::nets {
namespace {

vk::View act(vk::GraphBuilder& g, const char* name, uint64_t floats) {
  return g.tensor(name, floats * 4, vk::MemoryCategory::kActivations);
}

Expected<vk::TensorId> load_norm(vk::GraphBuilder& g, WeightStore& store, const TensorSource& src, const std::string& prefix,
                                 uint32_t c) {
  const uint64_t shape[] = {c};
  EP_ASSIGN_OR_RETURN(HostTensor w, src.get_shaped(prefix + ".weight", shape));
  EP_ASSIGN_OR_RETURN(HostTensor b, src.get_shaped(prefix + ".bias", shape));
  std::vector<float> p(w.data);
  p.insert(p.end(), b.data.begin(), b.data.end());
  return store.add(g, prefix, std::move(p));
}

Status add(vk::GraphBuilder& g, uint64_t floats, vk::View a, vk::View b, vk::View out) {
  ops::ElementwiseParams p;
  p.op = ops::ElementwiseOp::kAdd;
  p.count = static_cast<uint32_t>(floats);
  return ops::record_elementwise(g, p, a, b, out);
}

}  // namespace

Expected<GroundDecoderSpec> infer_ground_decoder_spec(const TensorSource& src) {
  GroundDecoderSpec s;
  EP_ASSIGN_OR_RETURN(auto inproj, src.shape("decoder.layers.0.self_attn.attn.in_proj_weight"));
  if (inproj.size() != 2 || inproj[0] != 3 * inproj[1]) return Status(StatusCode::kInvalidArgument, "decoder in_proj_weight must be [3D, D]");
  s.dims = uint32_t(inproj[1]);
  EP_ASSIGN_OR_RETURN(auto ffn, src.shape("decoder.layers.0.ffn.layers.0.0.weight"));
  s.ffn = uint32_t(ffn[0]);
  s.layers = 0;
  while (src.has("decoder.layers." + std::to_string(s.layers) + ".norms.0.weight")) ++s.layers;
  EP_ASSIGN_OR_RETURN(auto reg, src.shape("bbox_head.reg_branches.0.4.weight"));
  s.reg_outs = uint32_t(reg[0]);
  return s;
}

uint64_t GroundDecoder::cache_bytes() const {
  return uint64_t(spec_.tokens) * spec_.dims * 4 * (1 + 2 * layers_.size());
}

Expected<GroundDecoder> GroundDecoder::load(vk::GraphBuilder& g, WeightStore& store, const TensorSource& src,
                                            const GroundDecoderSpec& spec, CountSlots& counts) {
  const uint32_t D = spec.dims;
  if (!D || D % 4 || !spec.heads || D % spec.heads || (D / spec.heads) % 4 || spec.ffn % 4 || spec.reg_outs != 9) {
    return Status::error(StatusCode::kInvalidArgument, "grounding decoder: %u dims, %u heads, FFN %u, %u regression outputs",
                         D, spec.heads, spec.ffn, spec.reg_outs);
  }
  if (spec.tokens < 4 || spec.tokens % 4 || spec.queries < 4) {
    return Status::error(StatusCode::kInvalidArgument, "grounding decoder: token capacity %u must be a multiple of 4", spec.tokens);
  }
  GroundDecoder d;
  d.spec_ = spec;
  d.q_ = std::min(spec.queries, spec.tokens) / 4 * 4;
  const uint64_t before = store.bytes();
  auto linear = [&](const std::string& w, const std::string& b, uint32_t first, uint32_t rows, LinearOptions o) {
    o.first_row = first;
    o.rows = rows;
    o.fp16 = spec.fp16;
    return load_linear(g, store, src, w, b, o);
  };
  LinearOptions plain, relu, res;
  relu.act = ops::Activation::kRelu;
  res.residual = true;
  for (uint32_t i = 0; i < spec.layers; ++i) {
    const std::string lp = "decoder.layers." + std::to_string(i) + ".";
    Layer L;
    struct Named {
      const char* name;
      Attention* a;
    };
    for (Named n : {Named{"self_attn", &L.self_attn}, Named{"cross_attn_text", &L.text_attn}, Named{"cross_attn", &L.visual_attn}}) {
      const std::string w = lp + n.name + ".attn.in_proj_weight", b = lp + n.name + ".attn.in_proj_bias";
      Attention& a = *n.a;
      EP_ASSIGN_OR_RETURN(a.q, linear(w, b, 0, D, plain));
      EP_ASSIGN_OR_RETURN(a.k, linear(w, b, D, D, plain));
      EP_ASSIGN_OR_RETURN(a.v, linear(w, b, 2 * D, D, plain));
      if (n.a == &L.self_attn) {
        EP_ASSIGN_OR_RETURN(a.qk, linear(w, b, 0, 2 * D, plain));
      }
      if (n.a == &L.text_attn) {
        EP_ASSIGN_OR_RETURN(a.kv, linear(w, b, D, 2 * D, plain));
      }
      EP_ASSIGN_OR_RETURN(a.out, linear(lp + n.name + ".attn.out_proj.weight", lp + n.name + ".attn.out_proj.bias", 0, 0, res));
    }
    EP_ASSIGN_OR_RETURN(L.ffn0, linear(lp + "ffn.layers.0.0.weight", lp + "ffn.layers.0.0.bias", 0, 0, relu));
    EP_ASSIGN_OR_RETURN(L.ffn1, linear(lp + "ffn.layers.1.weight", lp + "ffn.layers.1.bias", 0, 0, res));
    for (int n = 0; n < 4; ++n) {
      EP_ASSIGN_OR_RETURN(L.norms[n], load_norm(g, store, src, lp + "norms." + std::to_string(n), D));
    }
    L.visual_k = g.tensor("decoder visual keys", uint64_t(spec.tokens) * D * 4, vk::MemoryCategory::kState);
    L.visual_v = g.tensor("decoder visual values", uint64_t(spec.tokens) * D * 4, vk::MemoryCategory::kState);
    d.layers_.push_back(std::move(L));
  }
  auto mlp = [&](const std::string& prefix, uint32_t k_pad, Mlp* m) -> Status {
    const std::string h = prefix + ".position_embedding_head.";
    LinearOptions first = relu;
    first.k_pad = k_pad;
    EP_ASSIGN_OR_RETURN(m->a, linear(h + "0.weight", h + "0.bias", 0, 0, first));
    EP_ASSIGN_OR_RETURN(m->b, linear(h + "3.weight", h + "3.bias", 0, 0, plain));
    return Status::ok();
  };
  EP_RETURN_IF_ERROR(mlp("decoder.self_posembed", ops::kBoxRowFloats, &d.self_pos_));
  EP_RETURN_IF_ERROR(mlp("decoder.cross_posembed", 4, &d.cross_pos_));
  EP_ASSIGN_OR_RETURN(d.reg0_, linear("bbox_head.reg_branches.0.0.weight", "bbox_head.reg_branches.0.0.bias", 0, 0, relu));
  EP_ASSIGN_OR_RETURN(d.reg2_, linear("bbox_head.reg_branches.0.2.weight", "bbox_head.reg_branches.0.2.bias", 0, 0, relu));
  LinearOptions reg_out = plain;
  reg_out.n_pad = ops::kBoxRowFloats;
  EP_ASSIGN_OR_RETURN(d.reg4_, linear("bbox_head.reg_branches.0.4.weight", "bbox_head.reg_branches.0.4.bias", 0, 0, reg_out));
  EP_ASSIGN_OR_RETURN(d.final_norm_, load_norm(g, store, src, "decoder.norm", D));
  {
    EP_ASSIGN_OR_RETURN(HostTensor b, src.get("bbox_head.cls_branches.0.bias"));
    if (b.data.size() != 1) return Status(StatusCode::kInvalidArgument, "bbox_head.cls_branches.0.bias must hold one value");
    d.cls_bias_ = b.data[0];
  }
  d.weight_bytes_ = store.bytes() - before;
  d.key_pos_ = g.tensor("decoder key positions", uint64_t(spec.tokens) * D * 4, vk::MemoryCategory::kState);
  const uint32_t Q = d.q_;
  d.outputs_.boxes = g.tensor("grounding boxes", uint64_t(Q) * ops::kBoxRowFloats * 4, vk::MemoryCategory::kStaging);
  d.outputs_.scores = g.tensor("grounding scores", uint64_t(Q) * 4, vk::MemoryCategory::kStaging);
  d.outputs_.source = g.tensor("grounding query rows", uint64_t(Q) * 4, vk::MemoryCategory::kStaging);
  d.outputs_.selected_index = counts.take();
  d.token_count_ = counts.take();
  d.kept_total_ = counts.take();
  d.equal_total_ = counts.take();
  if (spec.debug) {
    for (uint32_t i = 0; i < spec.layers; ++i) {
      d.debug_query_.push_back(g.tensor("debug decoder query", uint64_t(Q) * D * 4, vk::MemoryCategory::kState));
      d.debug_boxes_.push_back(g.tensor("debug decoder boxes", uint64_t(Q) * ops::kBoxRowFloats * 4, vk::MemoryCategory::kState));
    }
    d.debug_enc_ = g.tensor("debug selection scores", uint64_t(spec.tokens) * 4, vk::MemoryCategory::kState);
    d.debug_init_ = g.tensor("debug initial boxes", uint64_t(Q) * ops::kBoxRowFloats * 4, vk::MemoryCategory::kState);
  }
  return d;
}

Status GroundDecoder::record_mlp(vk::GraphBuilder& g, const Mlp& m, uint32_t rows, vk::View in, vk::View out) {
  vk::View hidden = act(g, "posembed hidden", uint64_t(rows) * m.a.out());
  EP_RETURN_IF_ERROR(m.a.record(g, rows, in, hidden));
  return m.b.record(g, rows, hidden, out);
}

Status GroundDecoder::record_regression(vk::GraphBuilder& g, vk::View q, vk::View seeds, vk::View boxes) {
  const uint32_t Q = q_, D = spec_.dims;
  vk::View r1 = act(g, "regression hidden", uint64_t(Q) * D), r2 = act(g, "regression hidden 2", uint64_t(Q) * D);
  vk::View delta = act(g, "regression out", uint64_t(Q) * ops::kBoxRowFloats);
  EP_RETURN_IF_ERROR(reg0_.record(g, Q, q, r1));
  EP_RETURN_IF_ERROR(reg2_.record(g, Q, r1, r2));
  EP_RETURN_IF_ERROR(reg4_.record(g, Q, r2, delta));
  return ops::record_box_decode(g, Q, spec_.voxel_size, spec_.min_size, seeds, delta, boxes);
}

Status GroundDecoder::record_scene(vk::GraphBuilder& g, vk::View feats, vk::View coords) {
  const uint32_t N = spec_.tokens, D = spec_.dims;
  feats_ = feats;
  coords_ = coords;
  vk::View xyz = act(g, "token xyz", uint64_t(N) * 4);
  EP_RETURN_IF_ERROR(ops::record_voxel_xyz(g, N, spec_.voxel_size, coords, xyz));
  EP_RETURN_IF_ERROR(record_mlp(g, cross_pos_, N, xyz, key_pos_));
  vk::View keys_in = act(g, "token keys in", uint64_t(N) * D);
  EP_RETURN_IF_ERROR(add(g, uint64_t(N) * D, feats, key_pos_, keys_in));
  for (const Layer& L : layers_) {
    EP_RETURN_IF_ERROR(L.visual_attn.k.record(g, N, keys_in, L.visual_k));
    EP_RETURN_IF_ERROR(L.visual_attn.v.record(g, N, feats, L.visual_v));
  }
  return Status::ok();
}

Status GroundDecoder::record_prompt(vk::GraphBuilder& g, uint32_t T, vk::View text, vk::View text_mask,
                                    vk::View visual_mask, bool quirk, vk::View counts) {
  const uint32_t N = spec_.tokens, D = spec_.dims, Q = q_, hd = D / spec_.heads;
  if (!T || T % 4) return Status::error(StatusCode::kInvalidArgument, "grounding decoder: %u text rows (a multiple of 4)", T);
  if (quirk && T != Q) return Status(StatusCode::kInvalidArgument, "grounding decoder: the key_pos fallback needs text rows = queries");
  if (!feats_.valid()) return Status(StatusCode::kFailedPrecondition, "grounding decoder: record_scene first");
  const float inv_sqrt_d = 1.f / std::sqrt(float(D));

  // Query selection by the contrastive score of the raw tokens.
  g.begin_stage("selection");
  vk::View enc = act(g, "selection logits", uint64_t(N) * T);
  ops::MatmulParams mp;
  mp.m = N, mp.k = D, mp.n = T, mp.w_layout = ops::WeightLayout::kNK;
  EP_RETURN_IF_ERROR(ops::record_matmul(g, mp, feats_, text, {}, {}, enc));
  vk::View enc_max = act(g, "selection scores", N);
  EP_RETURN_IF_ERROR(ops::record_row_max(g, {N, T, 0, inv_sqrt_d, cls_bias_, true, true}, enc, text_mask, visual_mask, enc_max));
  g.fill(counts.tensor, counts.offset + uint64_t(token_count_) * 4, 4, N);
  const uint64_t nw = uint64_t(N);
  vk::View keep = act(g, "selection keep", nw);
  ops::TopKScratch ts{act(g, "selection hist", ops::TopKScratch::hist_state_bytes() / 4), act(g, "selection equal", nw),
                      act(g, "selection equal prefix", nw), act(g, "selection blocks", ops::prefix_scan_scratch_bytes(N) / 4 + 1)};
  EP_RETURN_IF_ERROR(ops::record_topk_select(g, {Q, N, token_count_, equal_total_}, enc_max, ts, keep, counts));
  // Compacted in row order, then put in the official top-k order (descending score).
  vk::View rows_seeds = act(g, "selected seeds", uint64_t(Q) * 4), rows_content = act(g, "selected content", uint64_t(Q) * D);
  vk::View rows_source = act(g, "selected rows", Q), perm = act(g, "query order", Q);
  ops::CompactParams cp{D, N, Q, token_count_, outputs_.selected_index, kept_total_};
  EP_RETURN_IF_ERROR(ops::record_compact_rows(g, cp, keep, act(g, "selection prefix", nw), ts.scan_blocks, coords_, feats_,
                                              rows_seeds, rows_content, rows_source, counts));
  EP_RETURN_IF_ERROR(ops::record_query_order(g, Q, rows_source, enc_max, N, counts, outputs_.selected_index, perm));
  vk::View seeds = act(g, "query seeds", uint64_t(Q) * 4), q = act(g, "query content", uint64_t(Q) * D);
  EP_RETURN_IF_ERROR(ops::record_gather_rows(g, Q, 4, perm, rows_seeds, Q, seeds));
  EP_RETURN_IF_ERROR(ops::record_gather_rows(g, Q, D, perm, rows_content, Q, q));
  EP_RETURN_IF_ERROR(ops::record_gather_rows(g, Q, 1, perm, rows_source, Q, outputs_.source));
  vk::View qmask = act(g, "query mask", Q);
  EP_RETURN_IF_ERROR(ops::record_query_mask(g, Q, outputs_.source, enc_max, N, counts, outputs_.selected_index, qmask));
  vk::View box = act(g, "query boxes", uint64_t(Q) * ops::kBoxRowFloats);
  EP_RETURN_IF_ERROR(record_regression(g, q, seeds, box));
  if (spec_.debug) {
    g.copy(enc_max.tensor, enc_max.offset, debug_enc_, 0, uint64_t(N) * 4);
    g.copy(box.tensor, box.offset, debug_init_, 0, uint64_t(Q) * ops::kBoxRowFloats * 4);
  }

  const uint64_t qd = uint64_t(Q) * D;
  AttentionShape self_s{Q, Q, spec_.heads, hd, 2 * D, 2 * D, D, D, 1.f / std::sqrt(float(hd)), true};
  AttentionShape text_s{Q, T, spec_.heads, hd, D, quirk ? D : 2 * D, quirk ? D : 2 * D, D, self_s.scale, true};
  AttentionShape vis_s{Q, N, spec_.heads, hd, D, D, D, D, self_s.scale, true};
  ops::LayerNormParams ln{Q, D, 0, spec_.eps};
  for (size_t li = 0; li < layers_.size(); ++li) {
    const Layer& L = layers_[li];
    vk::View pos = act(g, "query pos", qd), qin = act(g, "query + pos", qd), ctx = act(g, "attention context", qd);
    g.begin_stage("self_attention");
    EP_RETURN_IF_ERROR(record_mlp(g, self_pos_, Q, box, pos));
    // Self-attention: queries and keys q + pos, values q.
    EP_RETURN_IF_ERROR(add(g, qd, q, pos, qin));
    vk::View qk = act(g, "self qk", 2 * qd), v = act(g, "self v", qd);
    EP_RETURN_IF_ERROR(L.self_attn.qk.record(g, Q, qin, qk));
    EP_RETURN_IF_ERROR(L.self_attn.v.record(g, Q, q, v));
    EP_RETURN_IF_ERROR(record_attention(g, self_s, qk, qk.at(uint64_t(D) * 4), v, qmask, ctx));
    vk::View q1 = act(g, "after self-attention", qd);
    EP_RETURN_IF_ERROR(L.self_attn.out.record(g, Q, ctx, q1, q));
    EP_RETURN_IF_ERROR(ops::record_layer_norm(g, ln, q1, L.norms[0], q1));
    // Text cross-attention.
    g.begin_stage("text_attention");
    EP_RETURN_IF_ERROR(add(g, qd, q1, pos, qin));
    vk::View qt = act(g, "text q", qd);
    EP_RETURN_IF_ERROR(L.text_attn.q.record(g, Q, qin, qt));
    if (!quirk) {
      vk::View kv = act(g, "text kv", uint64_t(T) * 2 * D);
      EP_RETURN_IF_ERROR(L.text_attn.kv.record(g, T, text, kv));
      EP_RETURN_IF_ERROR(record_attention(g, text_s, qt, kv, kv.at(uint64_t(D) * 4), text_mask, ctx));
    } else {
      vk::View kin = act(g, "text keys + query pos", uint64_t(T) * D), k = act(g, "text k", uint64_t(T) * D),
               tv = act(g, "text v", uint64_t(T) * D);
      EP_RETURN_IF_ERROR(add(g, uint64_t(T) * D, text, pos, kin));
      EP_RETURN_IF_ERROR(L.text_attn.k.record(g, T, kin, k));
      EP_RETURN_IF_ERROR(L.text_attn.v.record(g, T, text, tv));
      EP_RETURN_IF_ERROR(record_attention(g, text_s, qt, k, tv, text_mask, ctx));
    }
    vk::View q2 = act(g, "after text attention", qd);
    EP_RETURN_IF_ERROR(L.text_attn.out.record(g, Q, ctx, q2, q1));
    EP_RETURN_IF_ERROR(ops::record_layer_norm(g, ln, q2, L.norms[1], q2));
    // Visual cross-attention on the cached keys and values.
    g.begin_stage("visual_attention");
    EP_RETURN_IF_ERROR(add(g, qd, q2, pos, qin));
    vk::View qv = act(g, "visual q", qd);
    EP_RETURN_IF_ERROR(L.visual_attn.q.record(g, Q, qin, qv));
    EP_RETURN_IF_ERROR(record_attention(g, vis_s, qv, L.visual_k, L.visual_v, visual_mask, ctx));
    vk::View q3 = act(g, "after visual attention", qd);
    EP_RETURN_IF_ERROR(L.visual_attn.out.record(g, Q, ctx, q3, q2));
    EP_RETURN_IF_ERROR(ops::record_layer_norm(g, ln, q3, L.norms[2], q3));
    // FFN.
    g.begin_stage("ffn");
    vk::View h = act(g, "ffn hidden", uint64_t(Q) * spec_.ffn), q4 = act(g, "layer out", qd);
    EP_RETURN_IF_ERROR(L.ffn0.record(g, Q, q3, h));
    EP_RETURN_IF_ERROR(L.ffn1.record(g, Q, h, q4, q3));
    EP_RETURN_IF_ERROR(ops::record_layer_norm(g, ln, q4, L.norms[3], q4));
    // The layer's box from the fixed seed; the next layer's position input.
    g.begin_stage("regression");
    EP_RETURN_IF_ERROR(record_regression(g, q4, seeds, box));
    if (spec_.debug) {
      g.copy(q4.tensor, q4.offset, debug_query_[li], 0, qd * 4);
      g.copy(box.tensor, box.offset, debug_boxes_[li], 0, uint64_t(Q) * ops::kBoxRowFloats * 4);
    }
    q = q4;
  }
  // Scores of the last layer on LayerNorm(q).
  g.begin_stage("scores");
  vk::View hid = act(g, "decoder hidden", qd), logits = act(g, "score logits", uint64_t(Q) * T);
  EP_RETURN_IF_ERROR(ops::record_layer_norm(g, ln, q, final_norm_, hid));
  mp.m = Q;
  EP_RETURN_IF_ERROR(ops::record_matmul(g, mp, hid, text, {}, {}, logits));
  EP_RETURN_IF_ERROR(ops::record_row_max(g, {Q, T, 0, inv_sqrt_d, cls_bias_, true, true}, logits, text_mask, qmask,
                                         outputs_.scores));
  g.copy(box.tensor, box.offset, outputs_.boxes, 0, uint64_t(Q) * ops::kBoxRowFloats * 4);
  return g.status();
}

}  // namespace ep::nets
