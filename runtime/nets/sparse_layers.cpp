#include "embodied/nets/sparse_layers.h"

#include "embodied/ops/prefix_scan.h"

namespace ep::nets {

Expected<SparseConvLayer> load_sparse_conv(vk::GraphBuilder& g, WeightStore& store, const TensorSource& src,
                                           const std::string& prefix, uint32_t volume, uint32_t cin, uint32_t cout,
                                           ops::Activation act, bool residual, uint32_t out_capacity) {
  SparseConvLayer layer;
  layer.params.volume = volume;
  layer.params.cin = cin;
  layer.params.cout = cout;
  layer.params.act = act;
  layer.params.residual = residual;
  layer.params.out_capacity = out_capacity;
  EP_ASSIGN_OR_RETURN(auto shape, src.shape(prefix + ".kernel"));
  HostTensor w;
  if (shape.size() == 2 && volume == 1) {
    const uint64_t s2[] = {cin, cout};
    EP_ASSIGN_OR_RETURN(w, src.get_shaped(prefix + ".kernel", s2));
  } else {
    const uint64_t s3[] = {volume, cin, cout};
    EP_ASSIGN_OR_RETURN(w, src.get_shaped(prefix + ".kernel", s3));
  }
  std::vector<float> bias(cout, 0.f);
  if (src.has(prefix + ".bias")) {
    const uint64_t bs[] = {cout};
    EP_ASSIGN_OR_RETURN(HostTensor b, src.get_shaped(prefix + ".bias", bs));
    bias = std::move(b.data);
  }
  std::vector<float> pw(ops::sparse_conv_packed_weight_floats(layer.params));
  std::vector<float> pb(ops::sparse_conv_packed_bias_floats(layer.params));
  EP_RETURN_IF_ERROR(ops::pack_sparse_conv_weights(layer.params, w.data.data(), bias.data(), pw, pb));
  layer.weights = store.add(g, prefix + ".kernel", std::move(pw));
  layer.bias = store.add(g, prefix + ".bias", std::move(pb));
  return layer;
}

SetScratch make_set_scratch(vk::GraphBuilder& g, uint32_t capacity) {
  SetScratch s;
  s.capacity = capacity;
  const uint64_t b = ops::VoxelScratch::bytes_each(capacity);
  s.voxel.slots = g.tensor("set slots", b, vk::MemoryCategory::kActivations);
  s.voxel.flags = g.tensor("set flags", b, vk::MemoryCategory::kActivations);
  s.voxel.prefix = g.tensor("set prefix", b, vk::MemoryCategory::kActivations);
  s.voxel.scan_blocks = g.tensor("set scan blocks", ops::prefix_scan_scratch_bytes(capacity), vk::MemoryCategory::kActivations);
  return s;
}

Status record_downsampled_set(vk::GraphBuilder& g, const SparseTensor& in, const SparseTensor& out,
                              const SetScratch& scratch, vk::View counts, uint32_t scratch_count_index) {
  if (out.stride != 2 * in.stride) return Status(StatusCode::kInvalidArgument, "downsampled set: stride must double");
  if (scratch.capacity < in.capacity) return Status(StatusCode::kInvalidArgument, "downsampled set: scratch too small");
  ops::StridedSetParams p{static_cast<uint32_t>(out.stride), in.capacity, out.capacity};
  return ops::record_strided_set(g, p, in.coords, out.table, scratch.voxel, out.coords, counts,
                                 {in.count_index, out.count_index, scratch_count_index, 0xFFFFFFFFu, scratch_count_index + 1});
}

Status record_map(vk::GraphBuilder& g, const SparseTensor& out, const SparseTensor& in, uint32_t kernel, vk::View nbr,
                  vk::View counts) {
  ops::KernelMapParams p{kernel, in.stride, out.capacity, out.count_index};
  return ops::record_kernel_map(g, p, out.coords, in.table, nbr, counts);
}

Status record_layer(vk::GraphBuilder& g, const SparseConvLayer& layer, vk::View in_feats, vk::View nbr,
                    const SparseTensor& out, vk::View out_feats, vk::View residual, vk::View counts) {
  ops::SparseConvParams p = layer.params;
  if (p.out_capacity > out.capacity) return Status(StatusCode::kInvalidArgument, "sparse layer: output capacity too small");
  p.out_count_index = out.count_index;
  return ops::record_sparse_conv(g, p, in_feats, nbr, layer.weights, layer.bias, residual, out_feats, counts);
}

}  // namespace ep::nets
