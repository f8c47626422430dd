// EmbodiedScan's grounding neck (MinkNeck: FCAF3D-style, 1 class, pts_prune_threshold rows per
// level) on the device: the top-down pass of nets/top_down.h from the fused levels, with the
// 1-class conv_cls logit as the prune score. Its out_block features and voxel coordinates are
// the decoder's visual tokens, listed coarsest level first (3, 2, 1, 0) as the official
// concatenation does.
//
// Tokens live in one fixed-capacity tensor: level l's rows at [base(l), base(l) + capacity(l)),
// of which the first counts[count_index(l)] are valid this frame; the owner masks the others.
#pragma once

#include <array>
#include <string>

#include "embodied/nets/sparse_tensor.h"
#include "embodied/nets/tensor_source.h"
#include "embodied/nets/top_down.h"
#include "embodied/nets/weight_store.h"

namespace ep::nets {

struct MinkNeckSpec {
  std::string prefix = "neck_3d";
  std::array<uint32_t, 4> in_channels = {128, 256, 512, 1024};
  uint32_t out_channels = 256;
  uint32_t prune_budget = 1000;
  uint32_t max_rows = 200000;
};

Expected<MinkNeckSpec> infer_mink_neck_spec(const TensorSource& src, const std::string& prefix = "neck_3d");

class MinkNeck {
 public:
  static Expected<MinkNeck> load(vk::GraphBuilder& g, WeightStore& store, const TensorSource& src, const MinkNeckSpec& spec,
                                 const std::array<SparseTensor, 4>& levels, CountSlots& counts, bool dump);

  // token_feats [token_capacity()][out_channels], token_coords ivec4 [token_capacity()].
  Status record(vk::GraphBuilder& g, const std::array<SparseTensor, 4>& levels, vk::View counts, vk::View token_feats,
                vk::View token_coords);

  // A multiple of 4 (the tail rows are never valid).
  uint32_t token_capacity() const { return tokens_; }
  uint32_t base(int l) const { return base_[l]; }
  uint32_t capacity(int l) const { return top_down_.rows_capacity(l); }
  uint32_t count_index(int l) const { return count_index_[l]; }  // valid after record()
  const TopDown& top_down() const { return top_down_; }
  const MinkNeckSpec& spec() const { return spec_; }

 private:
  MinkNeckSpec spec_;
  TopDown top_down_;
  std::array<uint32_t, 4> base_{}, count_index_{};
  uint32_t tokens_ = 0;
};

}  // namespace ep::nets
