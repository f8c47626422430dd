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
  if (options.winograd && ops::winograd3d_shape(shape)) {
    auto plan = ops::plan_winograd3d(ctx.limits(), ctx.features(), shape, options.fp16_weights);
    if (plan) {  // otherwise the device rules it out: the direct convolution
      layer.winograd = std::move(plan).value();
      layer.chunks = layer.winograd->chunks;
      layer.bias_bytes = layer.winograd->packed_bias_floats() * 4;
      block_floats = layer.winograd->block_floats();
    }
  }
  if (options.winograd && ops::conv3d_gemm_shape(shape)) {
    auto plan = ops::plan_conv3d_gemm(ctx.limits(), ctx.features(), shape, options.fp16_weights);
    if (plan) {  // otherwise the device rules it out: the direct convolution
      layer.gemm = std::move(plan).value();
      layer.chunks = layer.gemm->chunks;
      layer.bias_bytes = layer.gemm->packed_bias_floats() * 4;
      block_floats = layer.gemm->block_floats();
    }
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
  // The neck's weights are most of the occupancy model (2.8 GB at full width): a layer's kernel
  // is read when its first chunk is uploaded and freed after its bias (declared last, uploaded
  // last), so only one layer's copy is ever on the host (nets/weight_store.h). A source that may
  // not outlive this call is read now.
  struct Staged {
    std::vector<float> w, bias, pw, pb;  // the kernel as stored, and the direct op's packing
    bool read = false;
  };
  auto st = std::make_shared<Staged>();
  // The Winograd or GEMM form: its weights packed from the kernel as stored, chunk by chunk.
  const std::optional<ops::Winograd3dPlan> plan = layer.winograd ? layer.winograd : layer.gemm;
  const bool gemm = layer.gemm.has_value();
  const uint64_t weight_floats = plan ? 0 : uint64_t(ops::conv3d_blocks(shape, t)) * block_floats;
  const uint64_t bias_floats = layer.bias_bytes / 4;
  auto stage = [st, &src, shape, t, plan, wkey, bkey, has_bias, weight_floats, bias_floats]() -> Status {
    if (st->read) return Status::ok();
    st->bias.assign(shape.cout, 0.f);
    if (has_bias) {
      EP_ASSIGN_OR_RETURN(HostTensor b, src.get(bkey));
      st->bias = std::move(b.data);
    }
    EP_ASSIGN_OR_RETURN(HostTensor w, src.get(wkey));
    st->pb.resize(bias_floats);
    if (plan) {
      // Transformed chunk by chunk when uploaded: the transformed kernels are 64/27 of the weights.
      EP_RETURN_IF_ERROR(ops::pack_winograd3d_bias(*plan, st->bias.data(), st->pb));
      st->w = std::move(w.data);
    } else {
      st->pw.resize(weight_floats);
      EP_RETURN_IF_ERROR(ops::pack_conv3d_weights(shape, t, w.data.data(), st->bias.data(), st->pw, st->pb));
    }
    st->read = true;
    return Status::ok();
  };
  if (!src.persistent()) EP_RETURN_IF_ERROR(stage());
  for (size_t i = 0; i < layer.chunks.size(); ++i) {
    const uint64_t first = layer.chunks.first[i], count = layer.chunks.count[i], n = count * block_floats;
    // Writes chunk i's packed floats into `out` (halves are rounded from them).
    auto chunk_floats = [st, stage, plan, gemm, first, count, block_floats](std::span<float> out) -> Status {
      EP_RETURN_IF_ERROR(stage());
      if (plan && gemm) {
        EP_RETURN_IF_ERROR(ops::pack_conv3d_gemm_weights(*plan, st->w.data(), first, count, out));
      } else if (plan) {
        EP_RETURN_IF_ERROR(ops::pack_winograd3d_weights(*plan, st->w.data(), first, count, out));
      } else {
        std::copy_n(st->pw.data() + first * block_floats, out.size(), out.data());
      }
      return Status::ok();
    };
    if (options.fp16_weights) {
      layer.weights.push_back(store.add_halves_deferred(g, wkey, n, [chunk_floats, n](std::span<uint16_t> out) {
        std::vector<float> f(n);
        EP_RETURN_IF_ERROR(chunk_floats(f));
        ops::floats_to_halves(f.data(), out.size(), out.data());
        return Status::ok();
      }));
    } else {
      layer.weights.push_back(store.add_deferred(g, wkey, n, chunk_floats));
    }
  }
  layer.bias = store.add_deferred(g, bkey, bias_floats, [st, stage](std::span<float> out) {
    EP_RETURN_IF_ERROR(stage());
    std::copy_n(st->pb.data(), out.size(), out.data());
    *st = Staged{};
    st->read = true;  // every chunk is uploaded before the bias
    return Status::ok();
  });
  return layer;
}

}  // namespace ep::nets
