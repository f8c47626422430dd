#include "embodied/nets/conv_layer.h"

namespace ep::nets {

Status ConvLayer::record(vk::GraphBuilder& g, vk::View input, vk::View output, vk::View residual) const {
  return ops::record_conv2d(g, shape, options, input, weights, bias, residual, output);
}

Expected<ConvLayer> load_conv_layer(vk::GraphBuilder& g, WeightStore& store, const TensorSource& src,
                                    const std::string& prefix, const ops::Conv2dShape& shape, ops::Activation act,
                                    bool residual) {
  ConvLayer layer;
  layer.shape = shape;
  layer.options.act = act;
  layer.options.residual = residual;
  const std::vector<uint64_t> wshape = {shape.cout, shape.cin, shape.kernel_h, shape.kernel_w};
  const std::string wkey = prefix + ".weight", bkey = prefix + ".bias";
  EP_RETURN_IF_ERROR(src.check_shape(wkey, wshape));
  const bool has_bias = src.has(bkey);
  const uint64_t bshape[] = {shape.cout};
  if (has_bias) EP_RETURN_IF_ERROR(src.check_shape(bkey, bshape));
  const ops::Conv2dOptions opt = layer.options;
  // Packed when uploaded (nets/weight_store.h): the host never holds every layer's copy at once.
  EP_ASSIGN_OR_RETURN(const WeightStore::TensorPair ids, store.add_packed_pair(
      g, src, wkey, ops::conv2d_packed_weight_floats(shape, opt), bkey, ops::conv2d_packed_bias_floats(shape, opt),
      [&src, shape, opt, wkey, bkey, has_bias](std::vector<float>& pw, std::vector<float>& pb) -> Status {
        EP_ASSIGN_OR_RETURN(HostTensor w, src.get(wkey));
        std::vector<float> bias(shape.cout, 0.f);
        if (has_bias) {
          EP_ASSIGN_OR_RETURN(HostTensor b, src.get(bkey));
          bias = std::move(b.data);
        }
        return ops::pack_conv2d_weights(shape, opt, w.data.data(), bias.data(), pw, pb);
      }));
  layer.weights = ids.weights;
  layer.bias = ids.bias;
  return layer;
}

}  // namespace ep::nets
