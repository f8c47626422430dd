#include "embodied/nets/conv3d_layer.h"

#include "embodied/ops/half.h"

#include <algorithm>
#include <memory>

namespace ep::nets {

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
  if (gemm) return ops::record_conv3d_gemm(g, *gemm, o, input, views, bias, residual, output);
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
  // The Winograd form (stride 1) or the implicit GEMM (stride 2, and the k2 s2 transposed) where
  // the shape and the device allow it; otherwise the direct convolution.
  auto take = [&](std::optional<ops::Winograd3dPlan>& slot, Expected<ops::Winograd3dPlan> plan) {
    if (!plan) return;
    slot = std::move(plan).value();
    layer.chunks = slot->chunks;
    layer.bias_bytes = slot->packed_bias_floats() * 4;
    block_floats = slot->block_floats();
  };
  if (options.winograd && ops::winograd3d_shape(shape)) {
    take(layer.winograd, ops::plan_winograd3d(ctx.limits(), ctx.features(), shape, options.fp16_weights));
  }
  if (options.winograd && ops::conv3d_gemm_shape(shape)) {
    take(layer.gemm, ops::plan_conv3d_gemm(ctx.limits(), ctx.features(), shape, options.fp16_weights));
  }
  if (!layer.winograd && !layer.gemm) {
    EP_ASSIGN_OR_RETURN(layer.chunks, ops::conv3d_chunks(shape, t, options.fp16_weights, ctx.limits().max_storage_buffer_range));
    layer.bias_bytes = ops::conv3d_packed_bias_floats(shape, t) * 4;
    block_floats = ops::conv3d_block_floats(shape, t);
  }
  if (store.plan_only()) {
    for (size_t i = 0; i < layer.chunks.size(); ++i) layer.weights.push_back(store.reserve(g, wkey, layer.chunks.bytes(i)));
    layer.bias = store.reserve(g, bkey, layer.bias_bytes);
    return layer;
  }
  const bool has_bias = src.has(bkey);
  if (has_bias) {
    const uint64_t bshape[] = {shape.cout};
    EP_RETURN_IF_ERROR(src.check_shape(bkey, bshape));
  }
  // The neck's weights are most of the occupancy model (2.8 GB at full width, one kernel 1 GB):
  // they are packed when uploaded, piece by piece (vk::GraphBuilder::PieceProducer), each piece
  // from the kernels of its own output channels read just then (TensorSource::read_range), so
  // the host holds one piece and its source rows, never a layer. A source that may not outlive
  // this call is read whole now.
  struct Staged {
    std::vector<float> w;  // the whole kernel as stored: only for a source that is not persistent
  };
  auto st = std::make_shared<Staged>();
  if (!src.persistent()) {
    EP_ASSIGN_OR_RETURN(HostTensor w, src.get(wkey));
    st->w = std::move(w.data);
  }
  // The Winograd or implicit-GEMM form packs from the kernel as stored; else the direct op's layout.
  const std::optional<ops::Winograd3dPlan> plan = layer.winograd ? layer.winograd : layer.gemm;
  const bool gemm = layer.gemm.has_value();
  const uint64_t bias_floats = layer.bias_bytes / 4;
  std::vector<float> pb(bias_floats), bias(shape.cout, 0.f);
  if (has_bias) {
    EP_ASSIGN_OR_RETURN(HostTensor b, src.get(bkey));
    bias = std::move(b.data);
  }
  if (plan) EP_RETURN_IF_ERROR(ops::pack_winograd3d_bias(*plan, bias.data(), pb));
  else EP_RETURN_IF_ERROR(ops::pack_conv3d_bias(shape, t, bias.data(), pb));
  // Packs blocks [b0, b0 + nb) into `out` from the source rows of their output channels.
  auto pack_blocks = [st, &src, shape, t, plan, gemm, wkey](uint32_t b0, uint32_t nb, std::span<float> out) -> Status {
    const auto [o0, o1] = plan ? ops::winograd3d_block_channels(*plan, b0, nb) : ops::conv3d_block_channels(shape, t, b0, nb);
    const uint64_t taps = shape.taps(), n = o1 - o0;
    std::vector<float> rows(n * shape.cin * taps);
    // [O][I][taps]: the channels' rows are one range; transposed [I][O][taps]: one per input channel.
    const bool strided = shape.transposed;
    const uint64_t runs = strided ? shape.cin : 1, run = strided ? n * taps : rows.size();
    for (uint64_t r = 0; r < runs; ++r) {
      const uint64_t first = strided ? (r * shape.cout + o0) * taps : uint64_t(o0) * shape.cin * taps;
      const std::span<float> to(rows.data() + r * run, run);
      if (st->w.empty()) EP_RETURN_IF_ERROR(src.read_range(wkey, first, to));
      else std::copy_n(st->w.data() + first, run, to.data());
    }
    if (plan && gemm) return ops::pack_conv3d_gemm_weight_rows(*plan, rows.data(), b0, nb, out);
    if (plan) return ops::pack_winograd3d_weight_rows(*plan, rows.data(), b0, nb, out);
    return ops::pack_conv3d_weight_blocks(shape, t, rows.data(), b0, nb, out);
  };
  for (size_t i = 0; i < layer.chunks.size(); ++i) {
    const uint32_t first = layer.chunks.first[i];
    const uint64_t n = layer.chunks.count[i] * block_floats;
    if (options.fp16_weights) {
      layer.weights.push_back(store.add_halves_deferred(
          g, wkey, n, block_floats, [pack_blocks, first, block_floats](uint64_t from, std::span<uint16_t> out) {
            std::vector<float> f(out.size());
            EP_RETURN_IF_ERROR(pack_blocks(first + uint32_t(from / block_floats), uint32_t(out.size() / block_floats), f));
            ops::floats_to_halves(f.data(), out.size(), out.data());
            return Status::ok();
          }));
    } else {
      layer.weights.push_back(store.add_deferred(g, wkey, n, block_floats,
                                                 [pack_blocks, first, block_floats](uint64_t from, std::span<float> out) {
                                                   return pack_blocks(first + uint32_t(from / block_floats),
                                                                      uint32_t(out.size() / block_floats), out);
                                                 }));
    }
  }
  layer.bias = store.add(g, bkey, std::move(pb));
  return layer;
}

}  // namespace ep::nets
