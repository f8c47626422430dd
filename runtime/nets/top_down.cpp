#include "embodied/nets/top_down.h"

#include <algorithm>

#include "embodied/nets/build_helpers.h"
#include "embodied/ops/compact_rows.h"
#include "embodied/ops/head_scores.h"
#include "embodied/ops/prefix_scan.h"
#include "embodied/ops/sparse_union.h"
#include "embodied/ops/topk_select.h"

namespace ep::nets {
namespace {

SparseTensor make_set(vk::GraphBuilder& g, const char* name, uint32_t channels, uint32_t capacity, int32_t stride,
                      CountSlots& counts, bool with_table) {
  SparseTensor t;
  t.channels = channels;
  t.capacity = capacity;
  t.stride = stride;
  t.count_index = counts.take();
  const std::string n(name);
  t.coords = activation(g, (n + " coords").c_str(), uint64_t(capacity) * 16);
  t.feats = activation(g, (n + " feats").c_str(), ops::sparse_feature_bytes(capacity, channels));
  if (with_table) t.table = make_voxel_table(g, name, ops::voxel_table_slots(capacity, capacity), vk::MemoryCategory::kActivations);
  return t;
}

// Copies `bytes` of an activation into a new state tensor for --dump (debug builds of the graph).
vk::TensorId dump_copy(vk::GraphBuilder& g, const char* name, vk::View src, uint64_t bytes) {
  vk::TensorId t = g.tensor(name, bytes, vk::MemoryCategory::kState);
  g.copy(src.tensor, src.offset, t, 0, bytes);
  return t;
}

}  // namespace

Expected<TopDown> TopDown::load(vk::GraphBuilder& g, WeightStore& store, const TensorSource& src, const TopDownSpec& spec,
                                const std::array<SparseTensor, 4>& in, CountSlots& counts, RowPredictor predictor,
                                bool dump) {
  TopDown h;
  h.spec_ = spec;
  h.dump_ = dump;
  h.predictor_ = std::move(predictor);
  h.predictor_.layer.params.identity = true;
  h.overflow_ = counts.take();
  const uint32_t o = spec.out_channels;
  uint32_t above_capacity = in[3].capacity;
  for (int l = 3; l >= 0; --l) {
    Level& L = h.levels_[l];
    const uint32_t c = spec.in_channels[l];
    if (in[l].channels != c) {
      return Status::error(StatusCode::kInvalidArgument, "%s level %d: input width %u, weights expect %u", spec.prefix.c_str(), l,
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
      const std::string up = level_key(spec.prefix, "up_block_", l + 1, ".0");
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
      EP_ASSIGN_OR_RETURN(L.up_conv, load_sparse_conv(g, store, src, level_key(spec.prefix, "up_block_", l + 1, ".3"), 27, c, c,
                                                      ops::Activation::kElu, false, children));
      L.up_conv.params.generated_map = true;  // the children of the level above
      L.children = make_set(g, "top-down children", c, children, in[l].stride, counts, true);
      L.united = make_set(g, "top-down union", c, united, in[l].stride, counts, false);
      L.kept = make_set(g, "top-down kept", c, rows_capacity, in[l].stride, counts, true);
      L.new_total = counts.take();
      L.kept_total = counts.take();
      L.equal_total = counts.take();
      L.up_params.in_count_index = 0;  // set per record from the level above
      L.up_params.out_count_index = L.children.count_index;
    }
    EP_ASSIGN_OR_RETURN(L.out_block, load_sparse_conv(g, store, src, level_key(spec.prefix, "out_block_", l, ".0"), 27, c, o,
                                                      ops::Activation::kElu, false, rows_capacity));
    L.out_block.params.generated_map = l < 3;  // kept rows of the union with the children
    h.rows_capacity_[l] = rows_capacity;
    above_capacity = rows_capacity;
  }
  uint32_t biggest = 0;
  for (int l = 0; l < 4; ++l) biggest = std::max({biggest, in[l].capacity, h.levels_[l].children.capacity, h.levels_[l].united.capacity});
  h.scratch_ = make_set_scratch(g, biggest);
  return h;
}

Status TopDown::record(vk::GraphBuilder& g, const std::array<SparseTensor, 4>& in, vk::View counts,
                       const std::array<vk::View, 4>& out_views,
                       const std::function<Status(int, const TopDownLevel&)>& per_level) {
  const uint32_t o = spec_.out_channels, P = predictor_.row_floats;
  const SparseTensor* above = nullptr;
  vk::View above_logit;
  for (int l = 3; l >= 0; --l) {
    const Level& L = levels_[l];
    TopDownDump& dump = dumps_[l];
    const SparseTensor* x = &in[l];
    if (l < 3) {
      // Generative upsampling of the level above, then its 3^3 conv on the children.
      ops::GenerativeConvParams up = L.up_params;
      up.in_capacity = above->capacity;
      up.in_count_index = above->count_index;
      vk::View up0 = activation(g, "top-down up0", ops::sparse_feature_bytes(L.children.capacity, L.children.channels));
      EP_RETURN_IF_ERROR(ops::record_generative_conv(g, up, above->feats, above->coords, L.up_weights, L.up_bias, up0,
                                                     L.children.coords, counts));
      EP_RETURN_IF_ERROR(ops::record_index_rows(g, L.children.coords, L.children.capacity, L.children.table, counts,
                                                L.children.count_index, overflow_));
      vk::View nbr = activation(g, "top-down up map", uint64_t(L.children.capacity) * 27 * 4);
      EP_RETURN_IF_ERROR(record_map(g, L.children, L.children, 3, nbr, counts));
      EP_RETURN_IF_ERROR(record_layer(g, L.up_conv, up0, nbr, L.children, L.children.feats, {}, counts));
      // Union with the backbone level (backbone rows first).
      const uint64_t bw = uint64_t(L.children.capacity) * 4;
      ops::SparseUnionScratch us{activation(g, "union dest", bw), activation(g, "union flags", bw), activation(g, "union prefix", bw),
                                 activation(g, "union blocks", ops::prefix_scan_scratch_bytes(L.children.capacity))};
      ops::SparseUnionParams up_union{L.children.channels, in[l].capacity, L.children.capacity, L.united.capacity,
                                      in[l].count_index, L.children.count_index, L.united.count_index, L.new_total, overflow_};
      EP_RETURN_IF_ERROR(ops::record_sparse_union(g, up_union, in[l].coords, in[l].feats, in[l].table, L.children.coords,
                                                  L.children.feats, us, L.united.coords, L.united.feats, counts));
      // Prune: interpolated coarse prune score, top budget rows kept in order.
      const uint64_t uw = uint64_t(L.united.capacity) * 4;
      vk::View score = activation(g, "prune score", uw);
      EP_RETURN_IF_ERROR(ops::record_prune_scores(g, {L.united.capacity, L.united.count_index, above->stride, above->capacity},
                                                  L.united.coords, above->table, above_logit, score, counts));
      vk::View keep = activation(g, "prune keep", uw);
      ops::TopKScratch ts{activation(g, "topk hist", ops::TopKScratch::hist_state_bytes()), activation(g, "topk equal", uw),
                          activation(g, "topk equal prefix", uw), activation(g, "topk blocks", ops::prefix_scan_scratch_bytes(L.united.capacity))};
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
      EP_RETURN_IF_ERROR(ops::record_compact_rows(g, cp, keep, activation(g, "prune prefix", uw), ts.scan_blocks, L.united.coords,
                                                  L.united.feats, L.kept.coords, L.kept.feats, {}, counts));
      EP_RETURN_IF_ERROR(ops::record_index_rows(g, L.kept.coords, L.kept.capacity, L.kept.table, counts, L.kept.count_index,
                                                overflow_));
      x = &L.kept;
    }
    // out_block and the predictor on this level's rows.
    SparseTensor y = *x;
    y.channels = o;
    vk::View nbr = activation(g, "top-down out map", uint64_t(x->capacity) * 27 * 4);
    EP_RETURN_IF_ERROR(record_map(g, *x, *x, 3, nbr, counts));
    vk::View out_feats =
        out_views[l].valid() ? out_views[l] : activation(g, "top-down out feats", ops::sparse_feature_bytes(x->capacity, o));
    EP_RETURN_IF_ERROR(record_layer(g, L.out_block, x->feats, nbr, y, out_feats, {}, counts));
    vk::View pred = activation(g, "top-down pred", uint64_t(x->capacity) * P * 4);
    ops::SparseConvParams pp = predictor_.layer.params;
    pp.out_capacity = x->capacity;
    pp.out_count_index = x->count_index;
    EP_RETURN_IF_ERROR(ops::record_sparse_conv(g, pp, out_feats, out_feats, predictor_.layer.weights, predictor_.layer.bias,
                                               {}, pred, counts));
    const uint64_t rw = uint64_t(x->capacity) * 4;
    vk::View max_logit = activation(g, "top-down max logit", rw);
    vk::View nms_key = activation(g, "top-down row key", rw);
    EP_RETURN_IF_ERROR(ops::record_row_scores(g, {x->capacity, x->count_index, P, predictor_.cls_offset, predictor_.classes},
                                              pred, max_logit, nms_key, counts));
    if (dump_) {
      dump.coords = dump_copy(g, "dump head coords", x->coords, uint64_t(x->capacity) * 16);
      dump.out_feats = dump_copy(g, "dump head out feats", out_feats, ops::sparse_feature_bytes(x->capacity, o));
      dump.pred = dump_copy(g, "dump head pred", pred, uint64_t(x->capacity) * P * 4);
      dump.rows_count = x->count_index;
    }
    if (per_level) EP_RETURN_IF_ERROR(per_level(l, TopDownLevel{x, out_feats, pred, max_logit, nms_key}));
    above = x;
    above_logit = max_logit;
  }
  return g.status();
}

}  // namespace ep::nets
