#include "embodied/nets/mink_neck.h"

namespace ep::nets {

Expected<MinkNeckSpec> infer_mink_neck_spec(const TensorSource& src, const std::string& prefix) {
  MinkNeckSpec spec;
  spec.prefix = prefix;
  for (int l = 0; l < 4; ++l) {
    EP_ASSIGN_OR_RETURN(auto s, src.shape(prefix + ".out_block_" + std::to_string(l) + ".0.kernel"));
    if (s.size() != 3 || s[0] != 27) {
      return Status::error(StatusCode::kInvalidArgument, "%s.out_block_%d.0.kernel has shape %s, expected [27, C, O]",
                           prefix.c_str(), l, shape_string(s).c_str());
    }
    spec.in_channels[l] = static_cast<uint32_t>(s[1]);
    spec.out_channels = static_cast<uint32_t>(s[2]);
  }
  EP_ASSIGN_OR_RETURN(auto cls, src.shape(prefix + ".conv_cls.kernel"));
  if (cls.size() != 2 || cls[0] != spec.out_channels || cls[1] != 1) {
    return Status::error(StatusCode::kInvalidArgument, "%s.conv_cls.kernel must be [%u, 1]", prefix.c_str(), spec.out_channels);
  }
  return spec;
}

Expected<MinkNeck> MinkNeck::load(vk::GraphBuilder& g, WeightStore& store, const TensorSource& src, const MinkNeckSpec& spec,
                                  const std::array<SparseTensor, 4>& levels, CountSlots& counts, bool dump) {
  if (spec.out_channels % 4) return Status(StatusCode::kInvalidArgument, "MinkNeck: output width must be a multiple of 4");
  MinkNeck n;
  n.spec_ = spec;
  const uint32_t o = spec.out_channels;
  RowPredictor predictor;  // conv_cls: one logit per row, padded to 4 floats
  predictor.row_floats = 4;
  predictor.cls_offset = 0;
  predictor.classes = 1;
  {
    const uint64_t sk[] = {o, 1}, sb[] = {1};
    EP_ASSIGN_OR_RETURN(HostTensor k, src.get_shaped(spec.prefix + ".conv_cls.kernel", sk));
    EP_ASSIGN_OR_RETURN(HostTensor b, src.get_shaped(spec.prefix + ".conv_cls.bias", sb));
    std::vector<float> w(size_t(o) * 4, 0.f), bias(4, 0.f);
    for (uint32_t i = 0; i < o; ++i) w[size_t(i) * 4] = k.data[i];
    bias[0] = b.data[0];
    MapTensorSource pred;
    pred.put("cls.kernel", {1, o, 4}, std::move(w));
    pred.put("cls.bias", {4}, std::move(bias));
    EP_ASSIGN_OR_RETURN(predictor.layer, load_sparse_conv(g, store, pred, "cls", 1, o, 4, ops::Activation::kNone, false,
                                                          spec.max_rows));
  }
  TopDownSpec ts{spec.prefix, spec.in_channels, o, spec.prune_budget, spec.max_rows};
  EP_ASSIGN_OR_RETURN(n.top_down_, TopDown::load(g, store, src, ts, levels, counts, std::move(predictor), dump));
  uint32_t base = 0;
  for (int l = 3; l >= 0; --l) {
    n.base_[l] = base;
    base += n.top_down_.rows_capacity(l);
  }
  n.tokens_ = (base + 3) / 4 * 4;
  return n;
}

Status MinkNeck::record(vk::GraphBuilder& g, const std::array<SparseTensor, 4>& levels, vk::View counts, vk::View token_feats,
                        vk::View token_coords) {
  const uint64_t row = uint64_t(spec_.out_channels) * 4;
  std::array<vk::View, 4> out;
  for (int l = 0; l < 4; ++l) out[l] = token_feats.at(uint64_t(base_[l]) * row);
  auto place = [&](int l, const TopDownLevel& lv) -> Status {
    count_index_[l] = lv.rows->count_index;
    g.copy(lv.rows->coords.tensor, lv.rows->coords.offset, token_coords.tensor, token_coords.offset + uint64_t(base_[l]) * 16,
           uint64_t(lv.rows->capacity) * 16);
    return g.status();
  };
  return top_down_.record(g, levels, counts, out, place);
}

}  // namespace ep::nets
