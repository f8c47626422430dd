// MinkowskiGenerativeConvolutionTranspose (kernel 2, stride 2): every input row p of stride t gets
// its 8 children p + (t/2) * (i, j, k) at rows 8p + (i + 2j + 4k), with
// out[8p + k] = act(bias + W[k]^T in[p]); W is ME's [8][Cin][Cout] with batch norm folded.
// The output count (8 x input rows) is written on the device.
#pragma once

#include <cstdint>
#include <span>

#include "embodied/core/status.h"
#include "embodied/ops/activation.h"
#include "embodied/vk/graph.h"

namespace ep::ops {

struct GenerativeConvParams {
  uint32_t cin = 0, cout = 0;
  Activation act = Activation::kNone;
  uint32_t in_capacity = 0;
  uint32_t in_count_index = 0, out_count_index = 0;
  int32_t in_stride = 2;  // t; children are at t / 2
  uint32_t out_capacity = 0;      // 0 = 8 x in_capacity; fewer drops the last children, counted
  uint32_t overflow_index = 0;    // counts[] slot for dropped children
  // Tile: RX parents x OCV output vec4s per invocation ({0, 0} = the widest the output fills, as
  // ops/sparse_conv picks it); the packed weights follow it. Reads through texel buffers when
  // `texel` and the views fit; weights shared across a subgroup by shuffles when `shared_weights`
  // and the device has them.
  uint32_t tile_rows = 0, tile_ocv = 0;
  bool texel = true;
  bool shared_weights = true;
  uint32_t out_rows() const { return out_capacity ? out_capacity : 8 * in_capacity; }
};

struct GenerativeConvTile {
  uint32_t rows = 0, ocv = 0;
};
GenerativeConvTile generative_conv_tile(const GenerativeConvParams& p);

uint64_t generative_conv_packed_weight_floats(const GenerativeConvParams& p);
uint64_t generative_conv_packed_bias_floats(const GenerativeConvParams& p);
Status pack_generative_conv_weights(const GenerativeConvParams& p, const float* weight_kio, const float* bias,
                                    std::span<float> packed_weights, std::span<float> packed_bias);

// coords_out / out hold out_rows() rows.
Status record_generative_conv(vk::GraphBuilder& g, const GenerativeConvParams& p, vk::View in, vk::View coords_in,
                              vk::View weights, vk::View bias, vk::View out, vk::View coords_out, vk::View counts);

void generative_conv_reference(const GenerativeConvParams& p, uint32_t rows, const float* in, const int32_t* coords_in4,
                               const float* weight_kio, const float* bias, float* out, int32_t* coords_out4);

}  // namespace ep::ops
