#include "embodied/nets/resnet.h"

#include "embodied/ops/upsample_add.h"

namespace ep::nets {
namespace {

ops::Conv2dShape conv_shape(uint32_t batch, uint32_t cin, uint32_t h, uint32_t w, uint32_t cout, uint32_t k,
                            uint32_t stride) {
  ops::Conv2dShape s;
  s.batch = batch; s.cin = cin; s.height = h; s.width = w; s.cout = cout;
  s.kernel_h = s.kernel_w = k; s.stride = stride; s.pad_h = s.pad_w = k / 2;
  return s;
}

double conv_macs(const ops::Conv2dShape& s) {
  return double(s.batch) * s.cout * s.cin * s.kernel_h * s.kernel_w * s.out_height() * s.out_width();
}

std::string layer_name(const std::string& prefix, int stage, size_t block, const char* conv) {
  return prefix + ".layer" + std::to_string(stage + 1) + "." + std::to_string(block) + "." + conv;
}

vk::View activation(vk::GraphBuilder& g, const char* name, uint64_t bytes) {
  return g.tensor(name, bytes, vk::MemoryCategory::kActivations);
}

}  // namespace

Expected<ResNetSpec> infer_resnet_spec(const TensorSource& src, const std::string& prefix) {
  ResNetSpec spec;
  spec.prefix = prefix;
  EP_ASSIGN_OR_RETURN(auto stem, src.shape(prefix + ".conv1.weight"));
  if (stem.size() != 4 || stem[1] != 3 || stem[2] != 7 || stem[3] != 7) {
    return Status::error(StatusCode::kInvalidArgument, "%s.conv1.weight has shape %s, expected [C, 3, 7, 7]",
                         prefix.c_str(), shape_string(stem).c_str());
  }
  spec.stem_channels = static_cast<uint32_t>(stem[0]);
  for (int s = 0; s < 4; ++s) {
    EP_ASSIGN_OR_RETURN(auto c1, src.shape(layer_name(prefix, s, 0, "conv1.weight")));
    spec.planes[s] = static_cast<uint32_t>(c1[0]);
    uint32_t n = 0;
    while (src.has(layer_name(prefix, s, n, "conv1.weight"))) ++n;
    spec.blocks[s] = n;
  }
  return spec;
}

Expected<ResNet> ResNet::load(vk::GraphBuilder& g, WeightStore& store, const TensorSource& src, const ResNetSpec& spec) {
  ResNet net;
  net.spec_ = spec;
  const uint32_t n = spec.batch;
  EP_ASSIGN_OR_RETURN(net.stem_, load_conv_layer(g, store, src, spec.prefix + ".conv1",
                                                 conv_shape(n, 3, spec.height, spec.width, spec.stem_channels, 7, 2),
                                                 ops::Activation::kRelu, false));
  uint32_t h = net.stem_.shape.out_height(), w = net.stem_.shape.out_width();
  net.pool_.batch = n;
  net.pool_.channels = ops::c4(spec.stem_channels) * 4;
  net.pool_.in_h = h;
  net.pool_.in_w = w;
  h = net.pool_.out_h();
  w = net.pool_.out_w();
  uint32_t cin = spec.stem_channels;
  for (int s = 0; s < 4; ++s) {
    const uint32_t p = spec.planes[s];
    if (spec.blocks[s] == 0) return Status::error(StatusCode::kInvalidArgument, "ResNet stage %d has no blocks", s + 1);
    for (uint32_t b = 0; b < spec.blocks[s]; ++b) {
      const uint32_t stride = (b == 0 && s > 0) ? 2 : 1;
      Bottleneck blk;
      EP_ASSIGN_OR_RETURN(blk.conv1, load_conv_layer(g, store, src, layer_name(spec.prefix, s, b, "conv1"),
                                                     conv_shape(n, cin, h, w, p, 1, 1), ops::Activation::kRelu, false));
      EP_ASSIGN_OR_RETURN(blk.conv2, load_conv_layer(g, store, src, layer_name(spec.prefix, s, b, "conv2"),
                                                     conv_shape(n, p, h, w, p, 3, stride), ops::Activation::kRelu, false));
      const uint32_t ho = blk.conv2.shape.out_height(), wo = blk.conv2.shape.out_width();
      EP_ASSIGN_OR_RETURN(blk.conv3, load_conv_layer(g, store, src, layer_name(spec.prefix, s, b, "conv3"),
                                                     conv_shape(n, p, ho, wo, 4 * p, 1, 1), ops::Activation::kRelu, true));
      blk.has_downsample = src.has(layer_name(spec.prefix, s, b, "downsample.0.weight"));
      if (blk.has_downsample) {
        EP_ASSIGN_OR_RETURN(blk.downsample, load_conv_layer(g, store, src, layer_name(spec.prefix, s, b, "downsample.0"),
                                                            conv_shape(n, cin, h, w, 4 * p, 1, stride),
                                                            ops::Activation::kNone, false));
      } else if (cin != 4 * p || stride != 1) {
        return Status::error(StatusCode::kInvalidArgument, "%s needs a downsample branch (in %u, out %u, stride %u)",
                             layer_name(spec.prefix, s, b, "").c_str(), cin, 4 * p, stride);
      }
      net.blocks_[s].push_back(blk);
      cin = 4 * p;
      h = ho;
      w = wo;
    }
  }
  return net;
}

std::array<FeatureMap, 4> ResNet::output_shapes() const {
  std::array<FeatureMap, 4> maps;
  for (int s = 0; s < 4; ++s) {
    const ConvLayer& last = blocks_[s].back().conv3;
    maps[s].batch = spec_.batch;
    maps[s].channels = last.shape.cout;
    maps[s].height = last.shape.out_height();
    maps[s].width = last.shape.out_width();
  }
  return maps;
}

Expected<std::array<FeatureMap, 4>> ResNet::record(vk::GraphBuilder& g, vk::View input,
                                                   std::array<vk::View, 4> outputs) const {
  std::array<FeatureMap, 4> maps = output_shapes();
  if (block_stages_) g.begin_stage("stem");
  vk::View stem_out = activation(g, "resnet stem", stem_.output_bytes());
  EP_RETURN_IF_ERROR(stem_.record(g, input, stem_out));
  vk::View x = activation(g, "resnet pool", pool_.out_floats() * 4);
  EP_RETURN_IF_ERROR(ops::record_max_pool2d(g, pool_, stem_out, x));
  for (int s = 0; s < 4; ++s) {
    for (size_t b = 0; b < blocks_[s].size(); ++b) {
      const Bottleneck& blk = blocks_[s][b];
      if (block_stages_) g.begin_stage("layer" + std::to_string(s + 1) + "." + std::to_string(b));
      vk::View t1 = activation(g, "bottleneck t1", blk.conv1.output_bytes());
      EP_RETURN_IF_ERROR(blk.conv1.record(g, x, t1));
      vk::View t2 = activation(g, "bottleneck t2", blk.conv2.output_bytes());
      EP_RETURN_IF_ERROR(blk.conv2.record(g, t1, t2));
      vk::View identity = x;
      if (blk.has_downsample) {
        identity = activation(g, "bottleneck downsample", blk.downsample.output_bytes());
        EP_RETURN_IF_ERROR(blk.downsample.record(g, x, identity));
      }
      const bool last = b + 1 == blocks_[s].size();
      vk::View out = (last && outputs[s].valid()) ? outputs[s] : activation(g, "bottleneck out", blk.conv3.output_bytes());
      EP_RETURN_IF_ERROR(blk.conv3.record(g, t2, out, identity));
      x = out;
    }
    maps[s].view = x;
  }
  return maps;
}

double ResNet::macs() const {
  double m = conv_macs(stem_.shape);
  for (const auto& stage : blocks_) {
    for (const Bottleneck& b : stage) {
      m += conv_macs(b.conv1.shape) + conv_macs(b.conv2.shape) + conv_macs(b.conv3.shape);
      if (b.has_downsample) m += conv_macs(b.downsample.shape);
    }
  }
  return m;
}

std::vector<std::pair<std::string, double>> ResNet::block_macs() const {
  std::vector<std::pair<std::string, double>> m;
  m.push_back({"stem", conv_macs(stem_.shape)});
  for (int s = 0; s < 4; ++s) {
    for (size_t i = 0; i < blocks_[s].size(); ++i) {
      const Bottleneck& b = blocks_[s][i];
      double v = conv_macs(b.conv1.shape) + conv_macs(b.conv2.shape) + conv_macs(b.conv3.shape);
      if (b.has_downsample) v += conv_macs(b.downsample.shape);
      m.push_back({"layer" + std::to_string(s + 1) + "." + std::to_string(i), v});
    }
  }
  return m;
}

Expected<FpnP2> FpnP2::load(vk::GraphBuilder& g, WeightStore& store, const TensorSource& src,
                            const std::array<FeatureMap, 4>& in, const std::string& prefix) {
  FpnP2 fpn;
  EP_ASSIGN_OR_RETURN(auto lat0, src.shape(prefix + ".lateral_convs.0.conv.weight"));
  fpn.channels_ = static_cast<uint32_t>(lat0[0]);
  for (int i = 0; i < 4; ++i) {
    EP_ASSIGN_OR_RETURN(fpn.lateral_[i],
                        load_conv_layer(g, store, src, prefix + ".lateral_convs." + std::to_string(i) + ".conv",
                                        conv_shape(in[i].batch, in[i].channels, in[i].height, in[i].width, fpn.channels_, 1, 1),
                                        ops::Activation::kNone, false));
  }
  EP_ASSIGN_OR_RETURN(fpn.output_conv_,
                      load_conv_layer(g, store, src, prefix + ".fpn_convs.0.conv",
                                      conv_shape(in[0].batch, fpn.channels_, in[0].height, in[0].width, fpn.channels_, 3, 1),
                                      ops::Activation::kNone, false));
  return fpn;
}

FeatureMap FpnP2::output_shape() const {
  const ops::Conv2dShape& s = output_conv_.shape;
  return {{}, s.batch, s.cout, s.out_height(), s.out_width()};
}

Expected<FeatureMap> FpnP2::record(vk::GraphBuilder& g, const std::array<FeatureMap, 4>& in, vk::View output) const {
  // Top-down: lateral_i += nearest_resize(lateral_{i+1}), from the coarsest level.
  vk::View lat[4];
  for (int i = 3; i >= 0; --i) {
    lat[i] = activation(g, "fpn lateral", lateral_[i].output_bytes());
    EP_RETURN_IF_ERROR(lateral_[i].record(g, in[i].view, lat[i]));
  }
  vk::View coarse = lat[3];
  for (int i = 2; i >= 0; --i) {
    ops::UpsampleAddParams p;
    p.batch = in[i].batch;
    p.channels = ops::c4(channels_) * 4;
    p.in_h = lateral_[i + 1].shape.out_height();
    p.in_w = lateral_[i + 1].shape.out_width();
    p.out_h = lateral_[i].shape.out_height();
    p.out_w = lateral_[i].shape.out_width();
    vk::View merged = activation(g, "fpn merged", p.out_floats() * 4);
    EP_RETURN_IF_ERROR(ops::record_upsample_add(g, p, coarse, lat[i], merged));
    coarse = merged;
  }
  FeatureMap out = output_shape();
  out.view = output.valid() ? output : activation(g, "fpn p2", output_conv_.output_bytes());
  EP_RETURN_IF_ERROR(output_conv_.record(g, coarse, out.view));
  return out;
}

double FpnP2::macs() const {
  double m = conv_macs(output_conv_.shape);
  for (const ConvLayer& l : lateral_) m += conv_macs(l.shape);
  return m;
}

}  // namespace ep::nets
