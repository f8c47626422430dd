#include "embodied/nets/fcaf3d_head.h"

#include <algorithm>

#include "embodied/nets/build_helpers.h"
#include "embodied/ops/compact_rows.h"
#include "embodied/ops/generative_conv.h"
#include "embodied/ops/prefix_scan.h"

namespace ep::nets {

uint32_t pred_row_floats(uint32_t classes) { return (kPredCls + classes + 3) / 4 * 4; }

Expected<HeadSpec> infer_head_spec(const TensorSource& src, const std::string& prefix) {
  HeadSpec spec;
  spec.prefix = prefix;
  for (int l = 0; l < 4; ++l) {
    EP_ASSIGN_OR_RETURN(auto s, src.shape(level_key(prefix, "out_block_", l, ".0.kernel")));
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
  const uint32_t o = spec.out_channels, P = pred_row_floats(spec.classes);
  h.scratch_counts_ = counts.take(2);

  // Shared predictors as one per-row linear layer [center | reg | cls] (padded).
  RowPredictor predictor;
  predictor.row_floats = P;
  predictor.cls_offset = kPredCls;
  predictor.classes = spec.classes;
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
    EP_ASSIGN_OR_RETURN(predictor.layer, load_sparse_conv(g, store, pred, "pred", 1, o, P, ops::Activation::kNone, false,
                                                          spec.max_rows));
  }
  TopDownSpec ts{spec.prefix, spec.in_channels, spec.out_channels, spec.prune_budget, spec.max_rows};
  EP_ASSIGN_OR_RETURN(h.top_down_, TopDown::load(g, store, src, ts, in, counts, std::move(predictor), dump));

  for (int l = 3; l >= 0; --l) {
    HeadLevelOutput& out = h.outputs_[l];
    out.count_index = counts.take();
    out.stride = in[l].stride;
    const uint32_t sel = std::min(spec.nms_pre, h.top_down_.rows_capacity(l));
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
  }
  return h;
}

Status Fcaf3dHead::record(vk::GraphBuilder& g, const std::array<SparseTensor, 4>& in, vk::View counts) {
  const uint32_t P = pred_row_floats(spec_.classes);
  auto nms_pre = [&](int l, const TopDownLevel& lv) -> Status {
    // nms_pre: the best rows by sigmoid(max logit) * sigmoid(center), compacted for the host.
    HeadLevelOutput& out = outputs_[l];
    out.rows_index = lv.rows->count_index;
    const SparseTensor* x = lv.rows;
    const uint32_t sel = static_cast<uint32_t>(g.tensor_bytes(out.source) / 4);
    const uint64_t rw = uint64_t(x->capacity) * 4;
    vk::View keep = activation(g, "nms_pre keep", rw);
    ops::TopKScratch ts{activation(g, "nms_pre hist", ops::TopKScratch::hist_state_bytes()), activation(g, "nms_pre equal", rw),
                        activation(g, "nms_pre equal prefix", rw), activation(g, "nms_pre blocks", ops::prefix_scan_scratch_bytes(x->capacity))};
    EP_RETURN_IF_ERROR(ops::record_topk_select(g, {spec_.nms_pre, x->capacity, x->count_index, scratch_counts_}, lv.nms_key,
                                               ts, keep, counts));
    ops::CompactParams cp{P, x->capacity, sel, x->count_index, out.count_index, scratch_counts_ + 1};
    // Predictor rows are plain floats: compact them as P-channel "features".
    return ops::record_compact_rows(g, cp, keep, activation(g, "nms_pre prefix", rw), ts.scan_blocks, x->coords, lv.pred,
                                    out.coords, out.pred, out.source, counts);
  };
  return top_down_.record(g, in, counts, {}, nms_pre);
}

}  // namespace ep::nets
