#include "embodied/nets/imvoxel_neck.h"

#include <algorithm>
#include <memory>

#include "embodied/ops/dense_grid.h"

namespace ep::nets {
namespace {

vk::View activation(vk::GraphBuilder& g, const char* name, uint64_t bytes) {
  return g.tensor(name, bytes, vk::MemoryCategory::kActivations);
}

ops::Conv3dShape conv_shape(uint32_t cin, std::array<uint32_t, 3> size, uint32_t cout, uint32_t kernel, uint32_t stride) {
  ops::Conv3dShape s;
  s.cin = cin;
  s.x = size[0];
  s.y = size[1];
  s.z = size[2];
  s.cout = cout;
  s.kernel = kernel;
  s.stride = stride;
  s.pad = kernel / 2;
  return s;
}

ops::Conv3dOptions conv_options(ops::Activation act, ops::Residual residual, bool fp16, bool winograd = true) {
  ops::Conv3dOptions o;
  o.act = act;
  o.residual = residual;
  o.fp16_weights = fp16;
  o.winograd = winograd;
  return o;
}

// Copies `bytes` of `from` into a tap view when one was asked for.
void tap(vk::GraphBuilder& g, vk::View to, vk::View from, uint64_t bytes) {
  if (to.valid()) g.copy(from.tensor, from.offset, to.tensor, to.offset, bytes);
}

}  // namespace

Expected<ImVoxelNeckSpec> infer_imvoxel_neck_spec(const TensorSource& src, const std::string& prefix) {
  ImVoxelNeckSpec s;
  s.prefix = prefix;
  EP_ASSIGN_OR_RETURN(auto first, src.shape(prefix + ".down_layer_0.0.conv1.weight"));
  EP_ASSIGN_OR_RETURN(auto out, src.shape(prefix + ".out_block_0.0.weight"));
  if (first.size() != 5 || out.size() != 5) return Status(StatusCode::kInvalidArgument, "neck: 3D kernels expected");
  s.in_channels = static_cast<uint32_t>(first[1]);
  s.out_channels = static_cast<uint32_t>(out[0]);
  s.blocks.clear();
  for (int i = 0; src.has(prefix + ".down_layer_" + std::to_string(i) + ".0.conv1.weight"); ++i) {
    uint32_t b = 0;
    while (src.has(prefix + ".down_layer_" + std::to_string(i) + "." + std::to_string(b) + ".conv1.weight")) ++b;
    s.blocks.push_back(b);
  }
  if (s.blocks.empty() || s.blocks.size() > 3) return Status(StatusCode::kInvalidArgument, "neck: 1 to 3 levels expected");
  return s;
}

std::array<uint32_t, 3> ImVoxelNeck::level_size(uint32_t i) const { return {spec_.x >> i, spec_.y >> i, spec_.z >> i}; }

uint64_t ImVoxelNeck::level_bytes(uint32_t i) const {
  const auto s = level_size(i);
  return ops::conv3d_volume_bytes(level_channels(i), s[0], s[1], s[2]);
}

Expected<ImVoxelNeck> ImVoxelNeck::load(vk::GraphBuilder& g, WeightStore& store, const TensorSource& src,
                                        const ImVoxelNeckSpec& spec) {
  ImVoxelNeck n;
  n.spec_ = spec;
  const uint32_t L = static_cast<uint32_t>(spec.blocks.size());
  if (L == 0 || L > 3) return Status(StatusCode::kInvalidArgument, "neck: 1 to 3 levels expected");
  if ((spec.x >> (L - 1)) << (L - 1) != spec.x || (spec.y >> (L - 1)) << (L - 1) != spec.y ||
      (spec.z >> (L - 1)) << (L - 1) != spec.z) {
    return Status(StatusCode::kInvalidArgument, "neck: the grid must halve exactly at every level");
  }
  const bool h = spec.fp16_weights, wg = spec.winograd;
  using ops::Activation;
  using ops::Residual;
  for (uint32_t i = 0; i < L; ++i) {
    Level lv;
    const std::string lp = spec.prefix + ".down_layer_" + std::to_string(i) + ".";
    const uint32_t c = n.level_channels(i);
    for (uint32_t b = 0; b < spec.blocks[i]; ++b) {
      const bool strided = i > 0 && b == 0;
      const uint32_t cin = strided ? n.level_channels(i - 1) : c;
      const auto in_size = strided ? n.level_size(i - 1) : n.level_size(i);
      const std::string bp = lp + std::to_string(b);
      ResModule m;
      EP_ASSIGN_OR_RETURN(m.conv1, load_conv3d_layer(g, store, src, bp + ".conv1", conv_shape(cin, in_size, c, 3, strided ? 2 : 1),
                                                     conv_options(Activation::kRelu, Residual::kNone, h, wg)));
      EP_ASSIGN_OR_RETURN(m.conv2, load_conv3d_layer(g, store, src, bp + ".conv2", conv_shape(c, n.level_size(i), c, 3, 1),
                                                     conv_options(Activation::kRelu, Residual::kBeforeActivation, h, wg)));
      if (strided) {
        m.has_downsample = true;
        EP_ASSIGN_OR_RETURN(m.downsample, load_conv3d_layer(g, store, src, bp + ".downsample.0", conv_shape(cin, in_size, c, 1, 2),
                                                            conv_options(Activation::kNone, Residual::kNone, h, wg)));
      }
      lv.blocks.push_back(std::move(m));
    }
    if (i > 0) {
      const std::string up = spec.prefix + ".up_block_" + std::to_string(i);
      const auto s = n.level_size(i);
      const uint32_t cp = n.level_channels(i - 1);
      EP_ASSIGN_OR_RETURN(lv.up_transposed, load_conv3d_layer(g, store, src, up + ".0", ops::conv_transpose3d_shape(c, s[0], s[1], s[2], cp),
                                                              conv_options(Activation::kRelu, Residual::kNone, h, wg)));
      // y_{i-1} = x_{i-1} + relu(bn(conv(.))): the residual is added after the activation.
      EP_ASSIGN_OR_RETURN(lv.up_conv, load_conv3d_layer(g, store, src, up + ".3", conv_shape(cp, n.level_size(i - 1), cp, 3, 1),
                                                        conv_options(Activation::kRelu, Residual::kAfterActivation, h, wg)));
    }
    n.levels_.push_back(std::move(lv));
  }
  EP_ASSIGN_OR_RETURN(n.out_block_, load_conv3d_layer(g, store, src, spec.prefix + ".out_block_0.0",
                                                      conv_shape(spec.in_channels, n.level_size(0), spec.out_channels, 3, 1),
                                                      conv_options(Activation::kRelu, Residual::kNone, h, wg)));
  return n;
}

Status ImVoxelNeck::record(vk::GraphBuilder& g, vk::View input, vk::View output, const NeckTaps* taps) const {
  const uint32_t L = levels();
  std::vector<vk::View> x(L);
  vk::View cur = input;
  for (uint32_t i = 0; i < L; ++i) {
    for (const ResModule& m : levels_[i].blocks) {
      vk::View h = activation(g, "neck hidden", m.conv1.output_bytes());
      EP_RETURN_IF_ERROR(m.conv1.record(g, cur, h));
      vk::View residual = cur;
      if (m.has_downsample) {
        residual = activation(g, "neck shortcut", m.downsample.output_bytes());
        EP_RETURN_IF_ERROR(m.downsample.record(g, cur, residual));
      }
      vk::View out = activation(g, "neck level", m.conv2.output_bytes());
      EP_RETURN_IF_ERROR(m.conv2.record(g, h, out, residual));
      cur = out;
    }
    x[i] = cur;
    if (taps) tap(g, taps->x[i], cur, level_bytes(i));
  }
  vk::View y = x[L - 1];
  for (int i = int(L) - 2; i >= 0; --i) {
    const Level& up = levels_[i + 1];
    vk::View u = activation(g, "neck up", up.up_transposed.output_bytes());
    EP_RETURN_IF_ERROR(up.up_transposed.record(g, y, u));
    vk::View sum = activation(g, "neck sum", up.up_conv.output_bytes());
    EP_RETURN_IF_ERROR(up.up_conv.record(g, u, sum, x[i]));
    if (taps && taps->up[i + 1].valid()) {
      // up_block output alone = sum - x_i: recorded as its own conv for the dump.
      EP_RETURN_IF_ERROR(up.up_conv.record_as(g, ops::Residual::kNone, u, taps->up[i + 1]));
    }
    if (taps) tap(g, taps->y[i], sum, level_bytes(i));
    y = sum;
  }
  EP_RETURN_IF_ERROR(out_block_.record(g, y, output));
  return g.status();
}

double ImVoxelNeck::macs() const {
  double m = out_block_.shape.macs();
  for (const Level& lv : levels_) {
    for (const ResModule& r : lv.blocks) m += r.conv1.shape.macs() + r.conv2.shape.macs() + (r.has_downsample ? r.downsample.shape.macs() : 0.0);
    if (!lv.up_transposed.weights.empty()) m += lv.up_transposed.shape.macs() + lv.up_conv.shape.macs();
  }
  return m;
}

uint64_t ImVoxelNeck::weight_bytes() const {
  uint64_t b = 0;
  for_each_layer([&](const Conv3dLayer& l) { b += l.weight_bytes(); });
  return b;
}

uint32_t ImVoxelNeck::gemm_layers() const {
  uint32_t n = 0;
  for (const Level& lv : levels_) {
    for (const ResModule& r : lv.blocks) {
      n += r.conv1.gemm.has_value() + r.conv2.gemm.has_value() + (r.has_downsample && r.downsample.gemm.has_value());
    }
    n += lv.up_transposed.gemm.has_value();
  }
  return n;
}

uint32_t ImVoxelNeck::winograd_layers() const {
  uint32_t n = 0;
  for_each_layer([&](const Conv3dLayer& l) { n += l.winograd.has_value(); });
  return n;
}

Expected<OccupancyHead> OccupancyHead::load(vk::GraphBuilder& g, WeightStore& store, const TensorSource& src,
                                            uint32_t in_channels, uint32_t x, uint32_t y, uint32_t z, bool fp16,
                                            const std::string& key) {
  EP_ASSIGN_OR_RETURN(auto shape, src.shape(key + ".weight"));
  if (shape.size() != 5) return Status::error(StatusCode::kInvalidArgument, "'%s.weight' must be a 1x1x1 Conv3d", key.c_str());
  OccupancyHead h;
  EP_ASSIGN_OR_RETURN(h.conv_, load_conv3d_layer(g, store, src, key, conv_shape(in_channels, {x, y, z}, uint32_t(shape[0]), 1, 1),
                                                 conv_options(ops::Activation::kNone, ops::Residual::kNone, fp16)));
  return h;
}

Status OccupancyHead::record(vk::GraphBuilder& g, vk::View input, vk::View logits, vk::View labels) const {
  EP_RETURN_IF_ERROR(conv_.record(g, input, logits));
  return ops::record_channel_argmax(g, classes(), cells(), logits, labels);
}

}  // namespace ep::nets
