// Dense 3D convolution and k2 s2 transposed convolution on the occupancy volume, batch norm
// folded into weights and bias, fused activation and residual add.
//
// Layout "C4 volume": [C/4][X][Y][Z][4] floats (channels padded to 4, Z innermost), the dense
// (C, X, Y, Z) volume of the occupancy network; kernel axes follow the tensor axes (PyTorch
// D = X, H = Y, W = Z). Weights come in PyTorch's layouts (Conv3d [O][I][kx][ky][kz],
// ConvTranspose3d [I][O][2][2][2]) and are packed once at start-up into output blocks of OCV
// vec4s. The full neck's tensors are larger than one storage binding (3072 x 3072 x 27 floats
// is ~1 GB): packed weights are split into chunks of whole output blocks, each at most one
// binding, one dispatch per chunk, and each chunk is its own tensor so that the graph packs
// them into allocations within maxMemoryAllocationSize. Weights may be stored as IEEE halves
// (fp16_weights), arithmetic stays fp32.
#pragma once

#include <cstdint>
#include <span>
#include <utility>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/ops/activation.h"
#include "embodied/vk/graph.h"

namespace ep::ops {

struct Conv3dShape {
  uint32_t cin = 0, x = 0, y = 0, z = 0;  // input
  uint32_t cout = 0;
  uint32_t kernel = 3;  // per axis, odd or 1
  uint32_t stride = 1;
  uint32_t pad = 1;
  bool transposed = false;  // ConvTranspose3d, kernel 2 stride 2 pad 0 (out = 2 * in)
  uint32_t out_x() const { return transposed ? 2 * x : (x + 2 * pad - kernel) / stride + 1; }
  uint32_t out_y() const { return transposed ? 2 * y : (y + 2 * pad - kernel) / stride + 1; }
  uint32_t out_z() const { return transposed ? 2 * z : (z + 2 * pad - kernel) / stride + 1; }
  uint32_t taps() const { return kernel * kernel * kernel; }
  double macs() const { return double(cin) * cout * taps() * (transposed ? double(x) * y * z : double(out_x()) * out_y() * out_z()); }
};
// A transposed k2 s2 shape (pad 0).
Conv3dShape conv_transpose3d_shape(uint32_t cin, uint32_t x, uint32_t y, uint32_t z, uint32_t cout);

// Output z values x output vec4s per invocation. {0, 0} = automatic.
struct Conv3dTile {
  uint32_t pz = 0, ocv = 0;
};

enum class Residual : uint32_t { kNone = 0, kBeforeActivation = 1, kAfterActivation = 2 };

struct Conv3dOptions {
  Activation act = Activation::kNone;
  // out = act(conv + bias + residual) (ResModule), or act(conv + bias) + residual (the neck's
  // top-down sum y_i = x_i + up_block(y_{i+1})).
  Residual residual = Residual::kNone;
  bool fp16_weights = false;
  Conv3dTile tile;
  bool shared_weights = true;  // false: the variant without subgroup shuffles
  bool texel = true;           // read the input and weights through texel buffers when they fit
  bool winograd = true;        // nets: stride-1 3x3x3 layers take ops/winograd3d where it applies
};

Conv3dTile conv3d_tile(const Conv3dShape& s, const Conv3dOptions& opt);

// Whether record_conv3d reads the input and the weights through texel buffers (faster on
// lavapipe): opt.texel, RGBA32F uniform texel buffers on the device (RGBA32UI too for fp16
// weights), the input within maxTexelBufferElements and every view at a texel-aligned offset.
// Storage buffers otherwise.
bool conv3d_texel_reads(const vk::DeviceLimits& limits, const vk::DeviceFeatures& features, const Conv3dShape& s,
                        const Conv3dOptions& opt, uint64_t input_offset, std::span<const vk::View> weights = {});

uint64_t conv3d_volume_bytes(uint32_t channels, uint32_t x, uint32_t y, uint32_t z);  // C4 volume
uint64_t conv3d_input_bytes(const Conv3dShape& s);
uint64_t conv3d_output_bytes(const Conv3dShape& s);
uint32_t conv3d_blocks(const Conv3dShape& s, Conv3dTile t);  // output blocks of OCV vec4s
uint64_t conv3d_block_floats(const Conv3dShape& s, Conv3dTile t);  // packed weights of one block
uint64_t conv3d_packed_bias_floats(const Conv3dShape& s, Conv3dTile t);

// How the packed weights are split: chunk i holds blocks [first[i], first[i] + count[i]).
struct Conv3dChunks {
  std::vector<uint32_t> first, count;
  uint64_t block_bytes = 0;  // stored bytes of one block (halves when fp16)
  uint64_t bytes(size_t i) const { return count[i] * block_bytes; }
  size_t size() const { return first.size(); }
};
// Chunks of at most `max_binding_bytes` (the device's maxStorageBufferRange).
Expected<Conv3dChunks> conv3d_chunks(const Conv3dShape& s, Conv3dTile t, bool fp16_weights, uint64_t max_binding_bytes);

// Packs Conv3d [O][I][k][k][k] (or ConvTranspose3d [I][O][2][2][2]) weights and [O] bias
// (null = 0) for tile t: packed_weights holds conv3d_blocks() * conv3d_block_floats() floats,
// block-major, so chunk i is the sub-span [first[i] * block_floats, +count[i] * block_floats).
Status pack_conv3d_weights(const Conv3dShape& s, Conv3dTile t, const float* weight, const float* bias,
                           std::span<float> packed_weights, std::span<float> packed_bias);
// The parts of it, for a loader that packs one piece of a layer at a time: blocks
// [first_block, first_block + block_count) (block_count * conv3d_block_floats() floats) from
// `rows`, the weights of the blocks' output channels [first, end) = conv3d_block_channels()
// alone ([end - first][I][taps], or [I][end - first][taps] when transposed); and the bias.
Status pack_conv3d_weight_blocks(const Conv3dShape& s, Conv3dTile t, const float* rows, uint32_t first_block,
                                 uint32_t block_count, std::span<float> packed);
Status pack_conv3d_bias(const Conv3dShape& s, Conv3dTile t, const float* bias, std::span<float> packed_bias);
std::pair<uint32_t, uint32_t> conv3d_block_channels(const Conv3dShape& s, Conv3dTile t, uint32_t first_block,
                                                    uint32_t block_count);

// Records the convolution: `weights[i]` holds chunk i (fp32 floats, or halves with
// fp16_weights) of `chunks`; `residual` is read unless opt.residual is kNone.
Status record_conv3d(vk::GraphBuilder& g, const Conv3dShape& s, const Conv3dOptions& opt, const Conv3dChunks& chunks,
                     vk::View input, std::span<const vk::View> weights, vk::View bias, vk::View residual,
                     vk::View output);

// Scalar reference on unpadded [C][X][Y][Z] floats, same weight layouts.
void conv3d_reference(const Conv3dShape& s, const Conv3dOptions& opt, const float* input, const float* weight,
                      const float* bias, const float* residual, float* output);

// [C][X][Y][Z] <-> C4 volume (padding channels zero).
void cxyz_to_c4(uint32_t c, uint64_t cells, const float* in, float* out);
void c4_to_cxyz(uint32_t c, uint64_t cells, const float* in, float* out);

}  // namespace ep::ops
