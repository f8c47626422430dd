#include "embodied/nets/conv3d_layer.h"

#include "embodied/ops/half.h"

namespace ep::nets {
namespace {

// Adds chunk `data` (packed floats) as a weights tensor, as halves with fp16 storage.
vk::TensorId add_chunk(vk::GraphBuilder& g, WeightStore& store, const std::string& key, bool fp16,
                       std::vector<float> data) {
  if (!fp16) return store.add(g, key, std::move(data));
  std::vector<uint16_t> h(data.size());
  ops::floats_to_halves(data.data(), data.size(), h.data());
  return store.add_halves(g, key, std::move(h));
}

}  // namespace

uint64_t Conv3dLayer::weight_bytes() const {
  uint64_t b = bias_bytes;
  for (size_t i = 0; i < chunks.size(); ++i) b += chunks.bytes(i);
  return b;
}

Status Conv3dLayer::record_as(vk::GraphBuilder& g, ops::Residual mode, vk::View input, vk::View output,
                              vk::View residual) const {
  std::vector<vk::View> views(weights.begin(), weights.end());
  ops::Conv3dOptions o = options;
  o.residual = mode;
  if (winograd) return ops::record_winograd3d(g, *winograd, o, input, views, bias, residual, output);
  return ops::record_conv3d(g, shape, o, chunks, input, views, bias, residual, output);
}

Expected<Conv3dLayer> load_conv3d_layer(vk::GraphBuilder& g, WeightStore& store, const TensorSource& src,
                                        const std::string& prefix, const ops::Conv3dShape& shape,
                                        const ops::Conv3dOptions& options) {
  Conv3dLayer layer;
  layer.shape = shape;
  layer.options = options;
  const uint64_t k = shape.kernel;
  const std::vector<uint64_t> wshape = shape.transposed ? std::vector<uint64_t>{shape.cin, shape.cout, k, k, k}
                                                        : std::vector<uint64_t>{shape.cout, shape.cin, k, k, k};
  const std::string wkey = prefix + ".weight", bkey = prefix + ".bias";
  EP_ASSIGN_OR_RETURN(std::vector<uint64_t> stored, src.shape(wkey));
  if (stored != wshape) {
    return Status::error(StatusCode::kInvalidArgument, "tensor '%s' has shape %s, expected %s", wkey.c_str(),
                         shape_string(stored).c_str(), shape_string(wshape).c_str());
  }
  const vk::Context& ctx = g.context();
  const ops::Conv3dTile t = ops::conv3d_tile(shape, options);
  uint64_t block_floats = 0;
  if (options.winograd && ops::winograd3d_shape(shape)) {
    auto plan = ops::plan_winograd3d(ctx.limits(), ctx.features(), shape, options.fp16_weights);
    if (plan) {  // otherwise the device rules it out: the direct convolution
      layer.winograd = std::move(plan).value();
      layer.chunks = layer.winograd->chunks;
      layer.bias_bytes = layer.winograd->packed_bias_floats() * 4;
      block_floats = layer.winograd->block_floats();
    }
  }
  if (!layer.winograd) {
    EP_ASSIGN_OR_RETURN(layer.chunks, ops::conv3d_chunks(shape, t, options.fp16_weights, ctx.limits().max_storage_buffer_range));
    layer.bias_bytes = ops::conv3d_packed_bias_floats(shape, t) * 4;
    block_floats = ops::conv3d_block_floats(shape, t);
  }
  if (store.plan_only()) {
    for (size_t i = 0; i < layer.chunks.size(); ++i) layer.weights.push_back(store.reserve(g, wkey, layer.chunks.bytes(i)));
    layer.bias = store.reserve(g, bkey, layer.bias_bytes);
    return layer;
  }
  std::vector<float> bias(shape.cout, 0.f);
  if (src.has(bkey)) {
    const uint64_t bshape[] = {shape.cout};
    EP_ASSIGN_OR_RETURN(HostTensor b, src.get_shaped(bkey, bshape));
    bias = std::move(b.data);
  }
  EP_ASSIGN_OR_RETURN(HostTensor w, src.get(wkey));
  std::vector<float> pb(layer.bias_bytes / 4);
  if (layer.winograd) {
    // Transformed chunk by chunk: the full neck's transformed kernels are 64/27 of its weights.
    const ops::Winograd3dPlan& p = *layer.winograd;
    EP_RETURN_IF_ERROR(ops::pack_winograd3d_bias(p, bias.data(), pb));
    for (size_t i = 0; i < layer.chunks.size(); ++i) {
      std::vector<float> chunk(layer.chunks.count[i] * block_floats);
      EP_RETURN_IF_ERROR(ops::pack_winograd3d_weights(p, w.data.data(), layer.chunks.first[i], layer.chunks.count[i], chunk));
      layer.weights.push_back(add_chunk(g, store, wkey, options.fp16_weights, std::move(chunk)));
    }
  } else {
    std::vector<float> pw(uint64_t(ops::conv3d_blocks(shape, t)) * block_floats);
    EP_RETURN_IF_ERROR(ops::pack_conv3d_weights(shape, t, w.data.data(), bias.data(), pw, pb));
    for (size_t i = 0; i < layer.chunks.size(); ++i) {
      const float* from = pw.data() + layer.chunks.first[i] * block_floats;
      std::vector<float> chunk = layer.chunks.size() == 1 && !options.fp16_weights
                                     ? std::move(pw)
                                     : std::vector<float>(from, from + layer.chunks.count[i] * block_floats);
      layer.weights.push_back(add_chunk(g, store, wkey, options.fp16_weights, std::move(chunk)));
    }
  }
  layer.bias = store.add(g, bkey, std::move(pb));
  return layer;
}

}  // namespace ep::nets
