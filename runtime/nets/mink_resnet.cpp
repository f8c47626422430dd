#include "embodied/nets/mink_resnet.h"

#include <algorithm>
#include <cmath>

namespace ep::nets {
namespace {

std::string block_name(const std::string& prefix, int stage, uint32_t block, const char* what) {
  return prefix + ".layer" + std::to_string(stage + 1) + "." + std::to_string(block) + "." + what;
}

vk::View scratch_feats(vk::GraphBuilder& g, const SparseTensor& t, const char* name) {
  return g.tensor(name, ops::sparse_feature_bytes(t.capacity, t.channels), vk::MemoryCategory::kActivations);
}

vk::View nbr_tensor(vk::GraphBuilder& g, const SparseTensor& out, uint32_t volume) {
  return g.tensor("kernel map", uint64_t(out.capacity) * volume * 4, vk::MemoryCategory::kActivations);
}

}  // namespace

std::array<uint32_t, 6> level_capacities(uint32_t input_capacity, float voxel_size, float surface_m2) {
  std::array<uint32_t, 6> caps{};
  uint32_t prev = input_capacity;
  for (int i = 0; i < 6; ++i) {
    const double cell = double(2 << i) * voxel_size;
    const double want = std::max(256.0, 1.5 * surface_m2 / (cell * cell));
    caps[i] = static_cast<uint32_t>(std::min<double>(prev, std::ceil(want)));
    prev = caps[i];
  }
  return caps;
}

Expected<MinkResNetSpec> infer_mink_resnet_spec(const TensorSource& src, const std::string& prefix) {
  MinkResNetSpec spec;
  spec.prefix = prefix;
  EP_ASSIGN_OR_RETURN(auto stem, src.shape(prefix + ".conv1.kernel"));
  if (stem.size() != 3 || stem[0] != 27) {
    return Status::error(StatusCode::kInvalidArgument, "%s.conv1.kernel has shape %s, expected [27, Cin, C]",
                         prefix.c_str(), shape_string(stem).c_str());
  }
  spec.in_channels = static_cast<uint32_t>(stem[1]);
  spec.stem_channels = static_cast<uint32_t>(stem[2]);
  for (int s = 0; s < 4; ++s) {
    EP_ASSIGN_OR_RETURN(auto c1, src.shape(block_name(prefix, s, 0, "conv1.kernel")));
    spec.channels[s] = static_cast<uint32_t>(c1[2]);
    uint32_t n = 0;
    while (src.has(block_name(prefix, s, n, "conv1.kernel"))) ++n;
    spec.blocks[s] = n;
  }
  return spec;
}

Expected<MinkResNet> MinkResNet::load(vk::GraphBuilder& g, WeightStore& store, const TensorSource& src,
                                      const MinkResNetSpec& spec, CountSlots& counts) {
  if (!spec.capacity) return Status(StatusCode::kInvalidArgument, "MinkResNet: zero capacity");
  MinkResNet net;
  net.spec_ = spec;
  const uint32_t cap = spec.capacity;
  EP_ASSIGN_OR_RETURN(net.stem_, load_sparse_conv(g, store, src, spec.prefix + ".conv1", 27, spec.in_channels,
                                                  spec.stem_channels, ops::Activation::kNone, false, cap));  // rows of s2
  net.norm_ = {spec.stem_channels, cap, 0, 1e-8f, ops::Activation::kRelu};  // capacity set below
  {
    const uint64_t shape[] = {spec.stem_channels};
    EP_ASSIGN_OR_RETURN(HostTensor w, src.get_shaped(spec.prefix + ".norm1.weight", shape));
    EP_ASSIGN_OR_RETURN(HostTensor b, src.get_shaped(spec.prefix + ".norm1.bias", shape));
    std::vector<float> affine(ops::instance_norm_affine_floats(net.norm_));
    EP_RETURN_IF_ERROR(ops::pack_instance_norm_affine(net.norm_, w.data.data(), b.data.data(), affine));
    net.norm_affine_ = store.add(g, spec.prefix + ".norm1", std::move(affine));
  }
  auto level_cap = [&](int i) {
    uint32_t c = spec.level_capacity[i] ? std::min(spec.level_capacity[i], cap) : cap;
    for (int j = 0; j < i; ++j) if (spec.level_capacity[j]) c = std::min(c, spec.level_capacity[j]);
    return c;
  };
  net.s2_ = make_sparse_tensor(g, "sparse s2", spec.stem_channels, level_cap(0), 2, counts);
  net.s4_ = make_sparse_tensor(g, "sparse s4", spec.stem_channels, level_cap(1), 4, counts);
  net.norm_.count_index = net.s2_.count_index;
  net.norm_.capacity = net.s2_.capacity;
  net.stem_.params.out_capacity = net.s2_.capacity;
  uint32_t cin = spec.stem_channels;
  for (int s = 0; s < 4; ++s) {
    const uint32_t c = spec.channels[s];
    net.levels_[s] = make_sparse_tensor(g, "sparse level", c, level_cap(2 + s), 8 << s, counts, true,
                                        spec.persistent_outputs ? vk::MemoryCategory::kState : vk::MemoryCategory::kActivations);
    const uint32_t lcap = net.levels_[s].capacity;
    for (uint32_t b = 0; b < spec.blocks[s]; ++b) {
      Block blk;
      EP_ASSIGN_OR_RETURN(blk.conv1, load_sparse_conv(g, store, src, block_name(spec.prefix, s, b, "conv1"), 27, cin, c,
                                                      ops::Activation::kRelu, false, lcap));
      EP_ASSIGN_OR_RETURN(blk.conv2, load_sparse_conv(g, store, src, block_name(spec.prefix, s, b, "conv2"), 27, c, c,
                                                      ops::Activation::kRelu, true, lcap));
      blk.has_downsample = src.has(block_name(spec.prefix, s, b, "downsample.0.kernel"));
      if (blk.has_downsample) {
        EP_ASSIGN_OR_RETURN(blk.downsample, load_sparse_conv(g, store, src, block_name(spec.prefix, s, b, "downsample.0"),
                                                             1, cin, c, ops::Activation::kNone, false, lcap));
      } else if (b == 0) {
        return Status::error(StatusCode::kInvalidArgument, "%s: the first block of a stage needs a downsample",
                             block_name(spec.prefix, s, b, "").c_str());
      }
      net.stages_[s].push_back(blk);
      cin = c;
    }
    if (spec.blocks[s] == 0) return Status::error(StatusCode::kInvalidArgument, "MinkResNet stage %d has no blocks", s + 1);
  }
  net.scratch_ = make_set_scratch(g, cap);
  net.scratch_counts_ = counts.take(2);
  net.norm_scratch_ = g.tensor("instance norm scratch", ops::instance_norm_scratch_bytes(net.norm_),
                               vk::MemoryCategory::kActivations);
  return net;
}

Status MinkResNet::record(vk::GraphBuilder& g, const SparseTensor& input, vk::View counts) const {
  if (input.capacity > spec_.capacity) return Status(StatusCode::kInvalidArgument, "MinkResNet: input larger than planned");
  // Stem: conv1 (stride 2) -> instance norm + ReLU -> max pool (stride 2).
  if (block_stages_) g.begin_stage("stem");
  EP_RETURN_IF_ERROR(record_downsampled_set(g, input, s2_, scratch_, counts, scratch_counts_));
  vk::View nbr = nbr_tensor(g, s2_, 27);
  EP_RETURN_IF_ERROR(record_map(g, s2_, input, 3, nbr, counts));
  vk::View conv_out = scratch_feats(g, s2_, "stem conv");
  EP_RETURN_IF_ERROR(record_layer(g, stem_, input.feats, nbr, s2_, conv_out, {}, counts));
  EP_RETURN_IF_ERROR(ops::record_instance_norm(g, norm_, conv_out, norm_affine_, norm_scratch_, s2_.feats, counts));
  EP_RETURN_IF_ERROR(record_downsampled_set(g, s2_, s4_, scratch_, counts, scratch_counts_));
  vk::View pool_nbr = nbr_tensor(g, s4_, 8);
  EP_RETURN_IF_ERROR(record_map(g, s4_, s2_, 2, pool_nbr, counts));
  EP_RETURN_IF_ERROR(ops::record_sparse_max_pool(g, {8, s4_.channels, s4_.capacity, s4_.count_index}, s2_.feats, pool_nbr,
                                                 s4_.feats, counts));

  const SparseTensor* prev = &s4_;
  for (int s = 0; s < 4; ++s) {
    const SparseTensor& lvl = levels_[s];
    if (block_stages_) g.begin_stage("layer" + std::to_string(s + 1) + ".0");
    EP_RETURN_IF_ERROR(record_downsampled_set(g, *prev, lvl, scratch_, counts, scratch_counts_));
    vk::View down_nbr = nbr_tensor(g, lvl, 27);
    EP_RETURN_IF_ERROR(record_map(g, lvl, *prev, 3, down_nbr, counts));
    vk::View corner_nbr = nbr_tensor(g, lvl, 1);
    EP_RETURN_IF_ERROR(record_map(g, lvl, *prev, 1, corner_nbr, counts));
    vk::View same_nbr = nbr_tensor(g, lvl, 27);
    EP_RETURN_IF_ERROR(record_map(g, lvl, lvl, 3, same_nbr, counts));
    vk::View x = prev->feats;
    for (size_t b = 0; b < stages_[s].size(); ++b) {
      const Block& blk = stages_[s][b];
      const bool first = b == 0;
      if (block_stages_ && !first) g.begin_stage("layer" + std::to_string(s + 1) + "." + std::to_string(b));
      vk::View t = scratch_feats(g, lvl, "block t");
      EP_RETURN_IF_ERROR(record_layer(g, blk.conv1, x, first ? down_nbr : same_nbr, lvl, t, {}, counts));
      vk::View identity = x;
      if (blk.has_downsample) {
        identity = scratch_feats(g, lvl, "block downsample");
        EP_RETURN_IF_ERROR(record_layer(g, blk.downsample, x, first ? corner_nbr : same_nbr, lvl, identity, {}, counts));
      }
      const bool last = b + 1 == stages_[s].size();
      vk::View out = last ? lvl.feats : scratch_feats(g, lvl, "block out");
      EP_RETURN_IF_ERROR(record_layer(g, blk.conv2, t, same_nbr, lvl, out, identity, counts));
      x = out;
    }
    prev = &lvl;
  }
  return Status::ok();
}

}  // namespace ep::nets
