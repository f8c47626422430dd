// Sparse layers loaded from a TensorSource (ME layout [K, Cin, Cout], folded bias `.bias`) and
// the strided-set / kernel-map plumbing between sparse tensors.
#pragma once

#include <string>

#include "embodied/nets/sparse_tensor.h"
#include "embodied/nets/tensor_source.h"
#include "embodied/nets/weight_store.h"
#include "embodied/ops/kernel_map.h"
#include "embodied/ops/sparse_conv.h"

namespace ep::nets {

struct SparseConvLayer {
  ops::SparseConvParams params;
  vk::TensorId weights = vk::kNoTensor, bias = vk::kNoTensor;
};

// `<prefix>.kernel` [volume, cin, cout] (or [cin, cout] for volume 1 when stored so) and an
// optional `<prefix>.bias` [cout].
Expected<SparseConvLayer> load_sparse_conv(vk::GraphBuilder& g, WeightStore& store, const TensorSource& src,
                                           const std::string& prefix, uint32_t volume, uint32_t cin, uint32_t cout,
                                           ops::Activation act, bool residual, uint32_t out_capacity);

// Scratch shared by the set builders of one graph (sized for the largest input).
struct SetScratch {
  ops::VoxelScratch voxel;
  uint32_t capacity = 0;
};
SetScratch make_set_scratch(vk::GraphBuilder& g, uint32_t capacity);

// Builds `out` (coords, table, count) as the stride-2 set of `in` (out.stride = 2 * in.stride).
Status record_downsampled_set(vk::GraphBuilder& g, const SparseTensor& in, const SparseTensor& out,
                              const SetScratch& scratch, vk::View counts, uint32_t scratch_count_index);

// nbr[out rows][kernel^3] looking up `in` from `out`'s coordinates.
Status record_map(vk::GraphBuilder& g, const SparseTensor& out, const SparseTensor& in, uint32_t kernel,
                  vk::View nbr, vk::View counts);

// Runs a loaded layer from `in_feats` rows (through nbr) to the rows of `out` (its count and
// capacity), writing `out_feats`.
Status record_layer(vk::GraphBuilder& g, const SparseConvLayer& layer, vk::View in_feats, vk::View nbr,
                    const SparseTensor& out, vk::View out_feats, vk::View residual, vk::View counts);

}  // namespace ep::nets
