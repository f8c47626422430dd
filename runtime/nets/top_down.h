// The FCAF3D top-down pass shared by the detection head (nets::Fcaf3dHead) and the grounding
// neck (nets::MinkNeck), on the device: from the coarsest input level, each finer level gets the
// generative upsampling of the level above (8 children per row, transposed conv + BN + ELU, 3^3
// conv + BN + ELU), is united with the backbone level (backbone rows first), pruned to the
// budget by the interpolated coarse prune score (ties to the lower row), then out_block (3^3
// conv + BN + ELU) and a per-row 1x1 predictor; the predictor's max over its class columns is
// the prune score of the level below.
//
// Capacities: each level's kept rows, generated children and union are fixed at start-up; rows
// beyond them are dropped and counted, never written out of bounds.
#pragma once

#include <array>
#include <functional>
#include <string>

#include "embodied/nets/sparse_layers.h"
#include "embodied/nets/sparse_tensor.h"
#include "embodied/nets/tensor_source.h"
#include "embodied/nets/weight_store.h"
#include "embodied/ops/generative_conv.h"

namespace ep::nets {

struct TopDownSpec {
  std::string prefix = "bbox_head";
  std::array<uint32_t, 4> in_channels = {128, 256, 512, 1024};
  uint32_t out_channels = 128;
  uint32_t prune_budget = 100000;
  uint32_t max_rows = 200000;  // cap on any level's children / union rows
};

// The per-row predictor on out_block's output: a 1x1 layer to `row_floats` floats whose columns
// cls_offset .. cls_offset + classes hold the logits the prune score is the max of.
struct RowPredictor {
  SparseConvLayer layer;
  uint32_t row_floats = 0, cls_offset = 0, classes = 0;
};

// One level as recorded: its rows and what the pass computed on them.
struct TopDownLevel {
  const SparseTensor* rows = nullptr;  // coords, table, count and capacity of the level's rows
  vk::View out_feats;                  // [capacity][out_channels]
  vk::View pred;                       // [capacity][row_floats]
  vk::View max_logit, nms_key;         // [capacity]: prune score; sigmoid(max) * sigmoid(pred[0])
};

// Debug copies of the intermediate tensors (docs/dump-names.md), when requested at load.
struct TopDownDump {
  vk::TensorId up_coords = vk::kNoTensor, up_feats = vk::kNoTensor;
  vk::TensorId union_coords = vk::kNoTensor, union_feats = vk::kNoTensor, prune_score = vk::kNoTensor;
  vk::TensorId keep = vk::kNoTensor, coords = vk::kNoTensor, out_feats = vk::kNoTensor, pred = vk::kNoTensor;
  uint32_t up_count = 0, union_count = 0, rows_count = 0;  // counts[] slots
  uint32_t up_channels = 0, union_channels = 0;
};

class TopDown {
 public:
  // `levels` describe the inputs (capacity, stride, channels); their views may be unset.
  static Expected<TopDown> load(vk::GraphBuilder& g, WeightStore& store, const TensorSource& src, const TopDownSpec& spec,
                                const std::array<SparseTensor, 4>& levels, CountSlots& counts, RowPredictor predictor,
                                bool dump);

  // Records the pass on the inputs (coords, feats, tables and counts valid this frame). Level l's
  // out_block output goes to out_views[l] when valid (rows of out_channels floats), else to an
  // activation. per_level is called for l = 3, 2, 1, 0 once the level is recorded.
  Status record(vk::GraphBuilder& g, const std::array<SparseTensor, 4>& levels, vk::View counts,
                const std::array<vk::View, 4>& out_views, const std::function<Status(int, const TopDownLevel&)>& per_level);

  // Rows a level can hold (level 3: its input's capacity).
  uint32_t rows_capacity(int l) const { return rows_capacity_[l]; }
  const std::array<TopDownDump, 4>& dumps() const { return dumps_; }
  bool dumping() const { return dump_; }
  const TopDownSpec& spec() const { return spec_; }
  const RowPredictor& predictor() const { return predictor_; }
  uint32_t overflow_index() const { return overflow_; }

 private:
  struct Level {
    SparseConvLayer out_block;
    SparseConvLayer up_conv;         // up_block_{l+1}.3 on the children (levels 0..2)
    vk::TensorId up_weights = vk::kNoTensor, up_bias = vk::kNoTensor;  // up_block_{l+1}.0
    ops::GenerativeConvParams up_params;
    SparseTensor children, united, kept;
    uint32_t new_total = 0, kept_total = 0, equal_total = 0;
  };
  TopDownSpec spec_;
  RowPredictor predictor_;
  std::array<Level, 4> levels_;
  std::array<uint32_t, 4> rows_capacity_{};
  std::array<TopDownDump, 4> dumps_;
  SetScratch scratch_;
  uint32_t overflow_ = 0;
  bool dump_ = false;
};

}  // namespace ep::nets
