// FCAF3D rotated head (EmbodiedScan's FCAF3DHeadRotMat) at inference, on the device: the
// top-down pass of nets/top_down.h from the coarsest fused level (generative upsampling, union
// with the fused backbone level, pruning to the configuration's budget by the interpolated
// coarse max-class logit, out_block), with the shared 1x1 predictors giving centerness, 12
// regression values and the class logits per row. Per level the nms_pre rows (top `nms_pre` by
// sigmoid(max logit) * sigmoid(centerness), or all) are compacted for the host, which decodes
// and runs the NMS (runtime/perception).
//
// Capacities: each level's kept rows, generated children and union are fixed at start-up
// (HeadCapacity); rows beyond them are dropped and counted, never written out of bounds.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "embodied/nets/sparse_layers.h"
#include "embodied/nets/sparse_tensor.h"
#include "embodied/nets/tensor_source.h"
#include "embodied/nets/top_down.h"
#include "embodied/nets/weight_store.h"
#include "embodied/ops/generative_conv.h"
#include "embodied/ops/head_scores.h"
#include "embodied/ops/sparse_union.h"
#include "embodied/ops/topk_select.h"

namespace ep::nets {

struct HeadSpec {
  std::string prefix = "bbox_head";
  std::array<uint32_t, 4> in_channels = {128, 256, 512, 1024};  // fused widths per level
  uint32_t out_channels = 128;
  uint32_t classes = 284;
  uint32_t prune_budget = 100000;  // per configuration: 100 000 multi-view, 20 000 continuous
  uint32_t nms_pre = 1000;
  uint32_t max_rows = 200000;      // cap on any level's children / union rows
};

Expected<HeadSpec> infer_head_spec(const TensorSource& src, const std::string& prefix = "bbox_head");

// Predictor row layout: [center, reg 0..11, cls 0..C-1], padded to a multiple of 4 floats.
constexpr uint32_t kPredCenter = 0, kPredReg = 1, kPredCls = 13;
uint32_t pred_row_floats(uint32_t classes);

// What the host reads per level after a run: the nms_pre rows, compacted.
struct HeadLevelOutput {
  uint32_t count_index = 0;        // counts[] slot: selected rows
  uint32_t rows_index = 0;         // counts[] slot: all rows of the level (before nms_pre)
  vk::TensorId coords = vk::kNoTensor;  // ivec4 [nms_pre]
  vk::TensorId pred = vk::kNoTensor;    // float [nms_pre][pred_row_floats]
  vk::TensorId source = vk::kNoTensor;  // uint [nms_pre]: row in the level
  int32_t stride = 8;
  float scale = 1.f;                    // bbox_head.scales.l
};

// Debug copies of the intermediate tensors (docs/dump-names.md), when requested at load.
using HeadLevelDump = TopDownDump;

class Fcaf3dHead {
 public:
  // `levels` describe the fused inputs (capacity, stride, channels); their views may be unset.
  static Expected<Fcaf3dHead> load(vk::GraphBuilder& g, WeightStore& store, const TensorSource& src,
                                   const HeadSpec& spec, const std::array<SparseTensor, 4>& levels, CountSlots& counts,
                                   bool dump);

  // Records the head on the fused levels (coords, feats, tables and counts valid this frame);
  // with dumps on, it also records the debug copies (dumps()).
  Status record(vk::GraphBuilder& g, const std::array<SparseTensor, 4>& levels, vk::View counts);

  const std::array<HeadLevelOutput, 4>& outputs() const { return outputs_; }
  const std::array<HeadLevelDump, 4>& dumps() const { return top_down_.dumps(); }
  const TopDown& top_down() const { return top_down_; }
  bool dumping() const { return top_down_.dumping(); }
  const HeadSpec& spec() const { return spec_; }
  uint32_t overflow_index() const { return top_down_.overflow_index(); }

 private:
  HeadSpec spec_;
  TopDown top_down_;
  std::array<HeadLevelOutput, 4> outputs_;
  uint32_t scratch_counts_ = 0;
};

}  // namespace ep::nets
