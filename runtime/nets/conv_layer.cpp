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
  const uint64_t wshape[] = {shape.cout, shape.cin, shape.kernel_h, shape.kernel_w};
  EP_ASSIGN_OR_RETURN(HostTensor w, src.get_shaped(prefix + ".weight", wshape));
  std::vector<float> bias(shape.cout, 0.f);
  if (src.has(prefix + ".bias")) {
    const uint64_t bshape[] = {shape.cout};
    EP_ASSIGN_OR_RETURN(HostTensor b, src.get_shaped(prefix + ".bias", bshape));
    bias = std::move(b.data);
  }
  std::vector<float> pw(ops::conv2d_packed_weight_floats(shape, layer.options));
  std::vector<float> pb(ops::conv2d_packed_bias_floats(shape, layer.options));
  EP_RETURN_IF_ERROR(ops::pack_conv2d_weights(shape, layer.options, w.data.data(), bias.data(), pw, pb));
  layer.weights = store.add(g, prefix + ".weight", std::move(pw));
  layer.bias = store.add(g, prefix + ".bias", std::move(pb));
  return layer;
}

}  // namespace ep::nets
