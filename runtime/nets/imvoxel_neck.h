// The occupancy network's dense 3D part on the device: EmbodiedScan's IndoorImVoxelNeck (the
// ImVoxelNet indoor 3D FPN) and the 1x1x1 occupancy head with its argmax.
//
//   x_0 = ResModule(in, in, 1)(input)         40 x 40 x 16 (official: 768 channels)
//   x_i = ResModule(c, 2c, 2)(x_{i-1})        20 x 20 x 8, 10 x 10 x 4 (1536, 3072)
//   y_{n-1} = x_{n-1};  y_i = x_i + up_block_{i+1}(y_{i+1})   (no activation after the sum)
//   out_0 = out_block_0(y_0)                  (128 channels); logits = occ.0(out_0) (81)
// ResModule: conv3 (stride s) BN ReLU conv3 BN, + identity or (k1 stride-2 conv + BN), ReLU;
// up_block: ConvTranspose3d k2 s2, BN, ReLU, conv3, BN, ReLU; out_block: conv3, BN, ReLU. Batch
// norms come folded from the model file (models/FORMAT.md 7.2). Volumes are C4 volumes
// (ops/conv3d.h); the layers are nets/conv3d_layer.h's (Winograd for the stride-1 3x3x3 ones).
#pragma once

#include <array>
#include <string>
#include <vector>

#include "embodied/nets/conv3d_layer.h"
#include "embodied/nets/tensor_source.h"
#include "embodied/nets/weight_store.h"

namespace ep::nets {

struct ImVoxelNeckSpec {
  std::string prefix = "neck_3d";
  uint32_t in_channels = 768;
  uint32_t out_channels = 128;
  std::vector<uint32_t> blocks = {1, 1, 1};  // ResModules per level
  uint32_t x = 40, y = 40, z = 16;
  bool fp16_weights = false;
  bool winograd = true;  // Winograd and the strided GEMM; false: every convolution direct (ops/conv3d)
};

// Widths and depths from the tensors under `prefix` (the grid size is the caller's).
Expected<ImVoxelNeckSpec> infer_imvoxel_neck_spec(const TensorSource& src, const std::string& prefix = "neck_3d");

// Copies of the intermediate volumes for dumps (docs/dump-names.md, occupancy): any valid view
// receives its tensor (C4 volumes of the level's size).
struct NeckTaps {
  std::array<vk::View, 3> x;    // down_layer_i outputs
  std::array<vk::View, 3> up;   // up_block_i outputs (index i = 1, 2)
  std::array<vk::View, 3> y;    // the top-down sums (index i = 0, 1)
};

class ImVoxelNeck {
 public:
  static Expected<ImVoxelNeck> load(vk::GraphBuilder& g, WeightStore& store, const TensorSource& src,
                                    const ImVoxelNeckSpec& spec);

  uint32_t levels() const { return static_cast<uint32_t>(levels_.size()); }
  uint32_t level_channels(uint32_t i) const { return spec_.in_channels << i; }
  std::array<uint32_t, 3> level_size(uint32_t i) const;
  uint64_t level_bytes(uint32_t i) const;
  uint64_t input_bytes() const { return level_bytes(0); }
  uint64_t output_bytes() const { return out_block_.output_bytes(); }

  // input: the [image, points] volume; output: out_block_0's (out_channels planes).
  Status record(vk::GraphBuilder& g, vk::View input, vk::View output, const NeckTaps* taps = nullptr) const;

  const ImVoxelNeckSpec& spec() const { return spec_; }
  double macs() const;
  uint64_t weight_bytes() const;
  uint32_t winograd_layers() const;  // convolutions that take the Winograd path
  uint32_t gemm_layers() const;      // strided and transposed convolutions that take the implicit GEMM
  // Every convolution of the neck (the level-0 one has no up block; a strided block's shortcut).
  template <typename F>
  void for_each_layer(F&& f) const {
    for (size_t i = 0; i < levels_.size(); ++i) {
      for (const ResModule& r : levels_[i].blocks) {
        f(r.conv1);
        f(r.conv2);
        if (r.has_downsample) f(r.downsample);
      }
      if (i > 0) {
        f(levels_[i].up_transposed);
        f(levels_[i].up_conv);
      }
    }
    f(out_block_);
  }

 private:
  struct ResModule {
    Conv3dLayer conv1, conv2;
    bool has_downsample = false;
    Conv3dLayer downsample;
  };
  struct Level {
    std::vector<ResModule> blocks;
    Conv3dLayer up_transposed, up_conv;  // up_block_i (levels i >= 1)
  };
  ImVoxelNeckSpec spec_;
  std::vector<Level> levels_;
  Conv3dLayer out_block_;
};

// bbox_head.occ.0 (1x1x1, no bias) and the per-cell argmax.
class OccupancyHead {
 public:
  static Expected<OccupancyHead> load(vk::GraphBuilder& g, WeightStore& store, const TensorSource& src,
                                      uint32_t in_channels, uint32_t x, uint32_t y, uint32_t z, bool fp16_weights,
                                      const std::string& key = "bbox_head.occ.0");
  uint32_t classes() const { return conv_.shape.cout; }
  uint64_t cells() const { return uint64_t(conv_.shape.x) * conv_.shape.y * conv_.shape.z; }
  uint64_t logits_bytes() const { return conv_.output_bytes(); }
  // logits: a C4 volume of classes() channels; labels: uint32 per cell.
  Status record(vk::GraphBuilder& g, vk::View input, vk::View logits, vk::View labels) const;
  double macs() const { return conv_.shape.macs(); }
  uint64_t weight_bytes() const { return conv_.weight_bytes(); }

 private:
  Conv3dLayer conv_;
};

}  // namespace ep::nets
