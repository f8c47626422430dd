// MinkResNet-34 (EmbodiedScan's mink_resnet.py with MinkowskiEngine's BasicBlock) on the device:
//   conv1 3^3 stride 2 -> instance norm + ReLU -> max-pool 2 stride 2 -> 4 stages of basic blocks
//   (3, 4, 6, 3), each stage's first block strided, outputs at strides 8/16/32/64 input voxels.
// Coordinate sets are built per frame from the input set (first-occurrence order), kernel maps
// from their hash tables; every buffer is sized from the input capacity at start-up.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "embodied/nets/sparse_layers.h"
#include "embodied/nets/sparse_tensor.h"
#include "embodied/nets/tensor_source.h"
#include "embodied/nets/weight_store.h"
#include "embodied/ops/sparse_norm.h"
#include "embodied/ops/sparse_pool.h"

namespace ep::nets {

struct MinkResNetSpec {
  std::string prefix = "backbone_3d";
  uint32_t in_channels = 3;
  uint32_t stem_channels = 64;
  std::array<uint32_t, 4> channels = {64, 128, 256, 512};
  std::array<uint32_t, 4> blocks = {3, 4, 6, 3};
  uint32_t capacity = 0;  // rows of the input set
  // Rows of the sets at strides 2, 4, 8, 16, 32, 64; 0 = the input capacity (every set is at
  // most as large as the one it comes from). See level_capacities().
  std::array<uint32_t, 6> level_capacity = {0, 0, 0, 0, 0, 0};
  // The four outputs (coordinates, features, tables) kept from frame to frame, so that a frame
  // whose input set did not change can reuse them without recording the pass again.
  bool persistent_outputs = false;
};

// Capacities for the strided sets from the input capacity and the largest scene surface the
// robot expects (m^2): a surface of area S has about S / (stride * voxel)^2 voxels at a stride;
// 1.5x headroom, at least 256, never more than the finer set. Rows beyond are dropped and counted.
std::array<uint32_t, 6> level_capacities(uint32_t input_capacity, float voxel_size, float surface_m2);

Expected<MinkResNetSpec> infer_mink_resnet_spec(const TensorSource& src, const std::string& prefix = "backbone_3d");

class MinkResNet {
 public:
  // `counts` hands out the counts[] slots the network's sets use.
  static Expected<MinkResNet> load(vk::GraphBuilder& g, WeightStore& store, const TensorSource& src,
                                   const MinkResNetSpec& spec, CountSlots& counts);

  // The four output sparse tensors (strides 8, 16, 32, 64); their tables stay valid after
  // record() for the head's lookups.
  const std::array<SparseTensor, 4>& outputs() const { return levels_; }

  // Records the forward pass from `input` (stride 1; coords, feats, table and count filled
  // by the voxelizer earlier in the same frame).
  Status record(vk::GraphBuilder& g, const SparseTensor& input, vk::View counts) const;

  const MinkResNetSpec& spec() const { return spec_; }
  // counts[] slots of the rows of every set the pass builds (strides 2, 4, 8, 16, 32, 64).
  std::array<uint32_t, 6> set_count_indices() const {
    return {s2_.count_index, s4_.count_index, levels_[0].count_index, levels_[1].count_index, levels_[2].count_index,
            levels_[3].count_index};
  }

  // Benchmarks: record() begins a timed stage per block ("stem", "layer1.0", ...: the names of
  // the reference's hooks; a stage's coordinate set and kernel maps join its first block).
  void set_block_stages(bool on) { block_stages_ = on; }

 private:
  struct Block {
    SparseConvLayer conv1, conv2;
    bool has_downsample = false;
    SparseConvLayer downsample;
  };
  MinkResNetSpec spec_;
  SparseConvLayer stem_;
  ops::InstanceNormParams norm_;
  vk::TensorId norm_affine_ = vk::kNoTensor;
  SparseTensor s2_, s4_;
  std::array<SparseTensor, 4> levels_;
  std::vector<Block> stages_[4];
  SetScratch scratch_;
  uint32_t scratch_counts_ = 0;
  vk::TensorId norm_scratch_ = vk::kNoTensor;
  bool block_stages_ = false;
};

}  // namespace ep::nets
