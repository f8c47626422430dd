#include "nets/fcaf3d_head.h"

#include <algorithm>

#include "ops/compact_rows.h"
#include "ops/generative_conv.h"
#include "ops/prefix_scan.h"

namespace ep::nets {
namespace {

std::string key(const std::string& prefix, const char* block, int level, const char* rest) {
  return prefix + "." + block + std::to_string(level) + rest;
}

vk::View act(vk::GraphBuilder& g, const char* name, uint64_t bytes) {
  return g.tensor(name, bytes, vk::MemoryCategory::kActivations);
}

// Copies `bytes` of an activation into a new state tensor for --dump (debug builds of the graph).
vk::TensorId dump_copy(vk::GraphBuilder& g, const char* name, vk::View src, uint64_t bytes) {
  vk::TensorId t = g.tensor(name, bytes, vk::MemoryCategory::kState);
  g.copy(src.tensor, src.offset, t, 0, bytes);
  return t;
}

}  // namespace

uint32_t pred_row_floats(uint32_t classes) { return (kPredCls + classes + 3) / 4 * 4; }

Expected<HeadSpec> infer_head_spec(const TensorSource& src, const std::string& prefix) {
  HeadSpec spec;
  spec.prefix = prefix;
  for (int l = 0; l < 4; ++l) {
    EP_ASSIGN_OR_RETURN(auto s, src.shape(key(prefix, "out_block_", l, ".0.kernel")));
    if (s.size() != 3 || s[0] != 27) {
      return Status::error(StatusCode::kInvalidArgument, "%s.out_block_%d.0.kernel has shape %s, expected [27, C, O]",
                           prefix.c_str(), l, shape_string(s).c_str());
    }
    spec.in_channels[l] = static_cast<uint32_t>(s[1]);
    spec.out_channels = static_cast<uint32_t>(s[2]);
  }
  EP_ASSIGN_OR_RETURN(auto cls, src.shape(prefix + ".conv_cls.kernel"));
  if (cls.size() != 2) return Status::error(StatusCode::kInvalidArgument, "%s.conv_cls.kernel must be [O, classes]", prefix.c_str());
  spec.classes = static_cast<uint32_t>(cls[1]);
  return spec;
}

Expected<Fcaf3dHead> Fcaf3dHead::load(vk::GraphBuilder& g, WeightStore& store, const TensorSource& src,
                                      const HeadSpec& spec, const std::array<SparseTensor, 4>& in, CountSlots& counts,
                                      bool dump) {
  Fcaf3dHead h;
  h.spec_ = spec;
  h.dump_ = dump;
  const uint32_t o = spec.out_channels, P = pred_row_floats(spec.classes);
  h.overflow_ = counts.take();
  h.scratch_counts_ = counts.take(2);

  // Shared predictors as one per-row linear layer [center | reg | cls] (padded).
  {
    const uint64_t sc[] = {o, 1}, sr[] = {o, 12}, scl[] = {o, spec.classes}, sb[] = {spec.classes};
    EP_ASSIGN_OR_RETURN(HostTensor center, src.get_shaped(spec.prefix + ".conv_center.kernel", sc));
    EP_ASSIGN_OR_RETURN(HostTensor reg, src.get_shaped(spec.prefix + ".conv_reg.kernel", sr));
    EP_ASSIGN_OR_RETURN(HostTensor cls, src.get_shaped(spec.prefix + ".conv_cls.kernel", scl));
    EP_ASSIGN_OR_RETURN(HostTensor cls_bias, src.get_shaped(spec.prefix + ".conv_cls.bias", sb));
    std::vector<float> w(size_t(o) * P, 0.f), b(P, 0.f);
    for (uint32_t i = 0; i < o; ++i) {
      w[size_t(i) * P + kPredCenter] = center.data[i];
      for (uint32_t r = 0; r < 12; ++r) w[size_t(i) * P + kPredReg + r] = reg.data[size_t(i) * 12 + r];
      for (uint32_t c = 0; c < spec.classes; ++c) w[size_t(i) * P + kPredCls + c] = cls.data[size_t(i) * spec.classes + c];
    }
    for (uint32_t c = 0; c < spec.classes; ++c) b[kPredCls + c] = cls_bias.data[c];
    MapTensorSource pred;
    pred.put("pred.kernel", {1, o, P}, std::move(w));
    pred.put("pred.bias", {P}, std::move(b));
    EP_ASSIGN_OR_RETURN(h.predictor_, load_sparse_conv(g, store, pred, "pred", 1, o, P, ops::Activation::kNone, false,
                                                       spec.max_rows));
    h.predictor_.params.identity = true;
  }

  uint32_t above_capacity = in[3].capacity;
  for (int l = 3; l >= 0; --l) {
    Level& L = h.levels_[l];
    const uint32_t c = spec.in_channels[l];
    if (in[l].channels != c) {
      return Status::error(StatusCode::kInvalidArgument, "head level %d: fused width %u, weights expect %u", l,
                           in[l].channels, c);
    }
    uint32_t rows_capacity = in[l].capacity;
    if (l < 3) {
      const uint32_t children = std::min<uint64_t>(8ull * above_capacity, spec.max_rows);
      const uint32_t united = std::min<uint64_t>(uint64_t(in[l].capacity) + children, spec.max_rows);
      rows_capacity = std::min(united, spec.prune_budget);
      L.up_params = {spec.in_channels[l + 1], c, ops::Activation::kElu, above_capacity, 0, 0, in[l + 1].stride, children,
                     h.overflow_};
      const uint64_t ws[] = {8, spec.in_channels[l + 1], c}, bs[] = {c};
      const std::string up = key(spec.prefix, "up_block_", l + 1, ".0");
      EP_ASSIGN_OR_RETURN(HostTensor w, src.get_shaped(up + ".kernel", ws));
      std::vector<float> bias(c, 0.f);
      if (src.has(up + ".bias")) {
        EP_ASSIGN_OR_RETURN(HostTensor b, src.get_shaped(up + ".bias", bs));
        bias = std::move(b.data);
      }
      std::vector<float> pw(ops::generative_conv_packed_weight_floats(L.up_params));
      std::vector<float> pb(ops::generative_conv_packed_bias_floats(L.up_params));
      EP_RETURN_IF_ERROR(ops::pack_generative_conv_weights(L.up_params, w.data.data(), bias.data(), pw, pb));
      L.up_weights = store.add(g, up + ".kernel", std::move(pw));
      L.up_bias = store.add(g, up + ".bias", std::move(pb));
      EP_ASSIGN_OR_RETURN(L.up_conv, load_sparse_conv(g, store, src, key(spec.prefix, "up_block_", l + 1, ".3"), 27, c, c,
                                                      ops::Activation::kElu, false, children));
      L.children = make_sparse_tensor(g, "head children", c, children, in[l].stride, counts, true);
      L.united = make_sparse_tensor(g, "head union", c, united, in[l].stride, counts, false);
      L.kept = make_sparse_tensor(g, "head kept", c, rows_capacity, in[l].stride, counts, true);
      L.new_total = counts.take();
      L.kept_total = counts.take();
      L.equal_total = counts.take();
      L.up_params.in_count_index = 0;  // set per record from the level above
      L.up_params.out_count_index = L.children.count_index;
    }
    EP_ASSIGN_OR_RETURN(L.out_block, load_sparse_conv(g, store, src, key(spec.prefix, "out_block_", l, ".0"), 27, c, o,
                                                      ops::Activation::kElu, false, rows_capacity));
    HeadLevelOutput& out = h.outputs_[l];
    out.count_index = counts.take();
    out.rows_index = l == 3 ? in[3].count_index : L.kept.count_index;
    out.stride = in[l].stride;
    const uint32_t sel = std::min(spec.nms_pre, rows_capacity);
    out.coords = g.tensor("head selected coords", uint64_t(sel) * 16, vk::MemoryCategory::kStaging);
    out.pred = g.tensor("head selected pred", uint64_t(sel) * P * 4, vk::MemoryCategory::kStaging);
    out.source = g.tensor("head selected rows", uint64_t(sel) * 4, vk::MemoryCategory::kStaging);
    if (src.has(spec.prefix + ".scales." + std::to_string(l) + ".scale")) {
      EP_ASSIGN_OR_RETURN(HostTensor s, src.get(spec.prefix + ".scales." + std::to_string(l) + ".scale"));
      if (s.data.size() != 1) return Status(StatusCode::kInvalidArgument, "head scale must be a scalar");
      out.scale = s.data[0];
    } else {
      return Status::error(StatusCode::kNotFound, "no tensor '%s.scales.%d.scale'", spec.prefix.c_str(), l);
    }
    above_capacity = rows_capacity;
  }
  uint32_t biggest = 0;
  for (int l = 0; l < 4; ++l) biggest = std::max({biggest, in[l].capacity, h.levels_[l].children.capacity, h.levels_[l].united.capacity});
  h.scratch_ = make_set_scratch(g, biggest);
  return h;
}

Status Fcaf3dHead::record(vk::GraphBuilder& g, const std::array<SparseTensor, 4>& in, vk::View counts) {
  const uint32_t o = spec_.out_channels, P = pred_row_floats(spec_.classes);
  const SparseTensor* above = nullptr;
  vk::View above_logit;
  for (int l = 3; l >= 0; --l) {
    const Level& L = levels_[l];
    HeadLevelDump& dump = dumps_[l];
    const SparseTensor* x = &in[l];
    if (l < 3) {
      // Generative upsampling of the level above, then its 3^3 conv on the children.
      ops::GenerativeConvParams up = L.up_params;
      up.in_capacity = above->capacity;
      up.in_count_index = above->count_index;
      vk::View up0 = act(g, "head up0", ops::sparse_feature_bytes(L.children.capacity, L.children.channels));
      EP_RETURN_IF_ERROR(ops::record_generative_conv(g, up, above->feats, above->coords, L.up_weights, L.up_bias, up0,
                                                     L.children.coords, counts));
      EP_RETURN_IF_ERROR(ops::record_index_rows(g, L.children.coords, L.children.capacity, L.children.table, counts,
                                                L.children.count_index, overflow_));
      vk::View nbr = act(g, "head up map", uint64_t(L.children.capacity) * 27 * 4);
      EP_RETURN_IF_ERROR(record_map(g, L.children, L.children, 3, nbr, counts));
      EP_RETURN_IF_ERROR(record_layer(g, L.up_conv, up0, nbr, L.children, L.children.feats, {}, counts));
      // Union with the fused backbone level (backbone rows first).
      const uint64_t bw = uint64_t(L.children.capacity) * 4;
      ops::SparseUnionScratch us{act(g, "union dest", bw), act(g, "union flags", bw), act(g, "union prefix", bw),
                                 act(g, "union blocks", ops::prefix_scan_scratch_bytes(L.children.capacity))};
      ops::SparseUnionParams up_union{L.children.channels, in[l].capacity, L.children.capacity, L.united.capacity,
                                      in[l].count_index, L.children.count_index, L.united.count_index, L.new_total, overflow_};
      EP_RETURN_IF_ERROR(ops::record_sparse_union(g, up_union, in[l].coords, in[l].feats, in[l].table, L.children.coords,
                                                  L.children.feats, us, L.united.coords, L.united.feats, counts));
      // Prune: interpolated coarse max logit, top budget rows kept in order.
      const uint64_t uw = uint64_t(L.united.capacity) * 4;
      vk::View score = act(g, "prune score", uw);
      EP_RETURN_IF_ERROR(ops::record_prune_scores(g, {L.united.capacity, L.united.count_index, above->stride, above->capacity},
                                                  L.united.coords, above->table, above_logit, score, counts));
      vk::View keep = act(g, "prune keep", uw);
      ops::TopKScratch ts{act(g, "topk hist", ops::TopKScratch::hist_state_bytes()), act(g, "topk equal", uw),
                          act(g, "topk equal prefix", uw), act(g, "topk blocks", ops::prefix_scan_scratch_bytes(L.united.capacity))};
      EP_RETURN_IF_ERROR(ops::record_topk_select(g, {spec_.prune_budget, L.united.capacity, L.united.count_index, L.equal_total},
                                                 score, ts, keep, counts));
      if (dump_) {
        dump.up_coords = dump_copy(g, "dump up coords", L.children.coords, uint64_t(L.children.capacity) * 16);
        dump.up_feats = dump_copy(g, "dump up feats", L.children.feats,
                                  ops::sparse_feature_bytes(L.children.capacity, L.children.channels));
        dump.union_coords = dump_copy(g, "dump union coords", L.united.coords, uint64_t(L.united.capacity) * 16);
        dump.union_feats = dump_copy(g, "dump union feats", L.united.feats,
                                     ops::sparse_feature_bytes(L.united.capacity, L.united.channels));
        dump.prune_score = dump_copy(g, "dump prune score", score, uw);
        dump.keep = dump_copy(g, "dump keep", keep, uw);
        dump.up_count = L.children.count_index;
        dump.union_count = L.united.count_index;
        dump.up_channels = dump.union_channels = L.children.channels;
      }
      ops::CompactParams cp{L.united.channels, L.united.capacity, L.kept.capacity, L.united.count_index, L.kept.count_index,
                            L.kept_total};
      EP_RETURN_IF_ERROR(ops::record_compact_rows(g, cp, keep, act(g, "prune prefix", uw), ts.scan_blocks, L.united.coords,
                                                  L.united.feats, L.kept.coords, L.kept.feats, {}, counts));
      EP_RETURN_IF_ERROR(ops::record_index_rows(g, L.kept.coords, L.kept.capacity, L.kept.table, counts, L.kept.count_index,
                                                overflow_));
      x = &L.kept;
    }
    // out_block and the shared predictors on this level's rows.
    SparseTensor y = *x;
    y.channels = o;
    vk::View nbr = act(g, "head out map", uint64_t(x->capacity) * 27 * 4);
    EP_RETURN_IF_ERROR(record_map(g, *x, *x, 3, nbr, counts));
    vk::View out_feats = act(g, "head out feats", ops::sparse_feature_bytes(x->capacity, o));
    EP_RETURN_IF_ERROR(record_layer(g, L.out_block, x->feats, nbr, y, out_feats, {}, counts));
    SparseTensor pred_rows = y;
    pred_rows.channels = P;
    vk::View pred = act(g, "head pred", uint64_t(x->capacity) * P * 4);
    ops::SparseConvParams pp = predictor_.params;
    pp.out_capacity = x->capacity;
    pp.out_count_index = x->count_index;
    EP_RETURN_IF_ERROR(ops::record_sparse_conv(g, pp, out_feats, out_feats, predictor_.weights, predictor_.bias, {}, pred,
                                               counts));
    const uint64_t rw = uint64_t(x->capacity) * 4;
    vk::View max_logit = act(g, "head max logit", rw);
    vk::View nms_key = act(g, "head nms key", rw);
    EP_RETURN_IF_ERROR(ops::record_row_scores(g, {x->capacity, x->count_index, P, kPredCls, spec_.classes}, pred, max_logit,
                                              nms_key, counts));
    if (dump_) {
      dump.coords = dump_copy(g, "dump head coords", x->coords, uint64_t(x->capacity) * 16);
      dump.out_feats = dump_copy(g, "dump head out feats", out_feats, ops::sparse_feature_bytes(x->capacity, o));
      dump.pred = dump_copy(g, "dump head pred", pred, uint64_t(x->capacity) * P * 4);
      dump.rows_count = x->count_index;
    }
    // nms_pre: the best rows by sigmoid(max logit) * sigmoid(center), compacted for the host.
    const HeadLevelOutput& out = outputs_[l];
    const uint32_t sel = static_cast<uint32_t>(g.tensor_bytes(out.source) / 4);
    vk::View keep = act(g, "nms_pre keep", rw);
    ops::TopKScratch ts{act(g, "nms_pre hist", ops::TopKScratch::hist_state_bytes()), act(g, "nms_pre equal", rw),
                        act(g, "nms_pre equal prefix", rw), act(g, "nms_pre blocks", ops::prefix_scan_scratch_bytes(x->capacity))};
    EP_RETURN_IF_ERROR(ops::record_topk_select(g, {spec_.nms_pre, x->capacity, x->count_index, scratch_counts_}, nms_key,
                                               ts, keep, counts));
    ops::CompactParams cp{P, x->capacity, sel, x->count_index, out.count_index, scratch_counts_ + 1};
    // Predictor rows are plain floats: compact them as P-channel "features".
    EP_RETURN_IF_ERROR(ops::record_compact_rows(g, cp, keep, act(g, "nms_pre prefix", rw), ts.scan_blocks, x->coords, pred,
                                                out.coords, out.pred, out.source, counts));
    above = x;
    above_logit = max_logit;
  }
  return Status::ok();
}

}  // namespace ep::nets
