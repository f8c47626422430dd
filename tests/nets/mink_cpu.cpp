#include "mink_cpu.h"

#include <cmath>
#include <map>
#include <random>
#include <string>

#include "embodied/ops/sparse_conv.h"
#include "embodied/ops/sparse_norm.h"
#include "embodied/ops/sparse_pool.h"
#include "embodied/ops/voxel_hash.h"

namespace ep::test {
namespace {

std::string blk(const nets::MinkResNetSpec& s, int stage, uint32_t b) {
  return s.prefix + ".layer" + std::to_string(stage + 1) + "." + std::to_string(b);
}

std::map<ops::Coord, uint32_t> index(const CpuSparse& t) {
  std::map<ops::Coord, uint32_t> m;
  for (uint32_t r = 0; r < t.coords.size(); ++r) m[t.coords[r]] = r;
  return m;
}

CpuSparse downsample_set(const CpuSparse& in, uint32_t channels) {
  CpuSparse out;
  out.stride = in.stride * 2;
  out.channels = channels;
  ops::strided_set_reference(out.stride, in.coords, &out.coords);
  return out;
}

std::vector<float> conv(const nets::TensorSource& src, const std::string& prefix, uint32_t kernel, const CpuSparse& out,
                        const CpuSparse& in, const std::vector<float>& in_feats, uint32_t cout, ops::Activation act,
                        const std::vector<float>* residual) {
  ops::KernelMapParams kp{kernel, in.stride, uint32_t(out.coords.size()), 0};
  std::vector<uint32_t> nbr;
  ops::kernel_map_reference(kp, out.coords, index(in), &nbr);
  ops::SparseConvParams p;
  p.volume = kp.volume();
  p.cin = in.channels;
  p.cout = cout;
  p.act = act;
  p.residual = residual != nullptr;
  auto w = src.get(prefix + ".kernel");
  auto b = src.get(prefix + ".bias");
  std::vector<float> y(out.coords.size() * cout);
  ops::sparse_conv_reference(p, nbr, in_feats.data(), w->data.data(), b ? b->data.data() : nullptr,
                             residual ? residual->data() : nullptr, y.data());
  return y;
}

void put(nets::MapTensorSource& src, const std::string& name, std::vector<uint64_t> shape, std::mt19937& rng, float scale,
         float offset = 0.f) {
  size_t n = 1;
  for (uint64_t d : shape) n *= d;
  std::uniform_real_distribution<float> u(-scale, scale);
  std::vector<float> v(n);
  for (float& x : v) x = offset + u(rng);
  src.put(name, std::move(shape), std::move(v));
}

}  // namespace

std::array<CpuSparse, 4> mink_resnet_cpu(const nets::TensorSource& src, const nets::MinkResNetSpec& spec,
                                         const CpuSparse& input) {
  CpuSparse s2 = downsample_set(input, spec.stem_channels);
  std::vector<float> stem = conv(src, spec.prefix + ".conv1", 3, s2, input, input.feats, spec.stem_channels,
                                 ops::Activation::kNone, nullptr);
  ops::InstanceNormParams np{spec.stem_channels, 0, 0, 1e-8f, ops::Activation::kRelu};
  s2.feats.resize(stem.size());
  ops::instance_norm_reference(np, uint32_t(s2.coords.size()), stem.data(), src.get(spec.prefix + ".norm1.weight")->data.data(),
                               src.get(spec.prefix + ".norm1.bias")->data.data(), s2.feats.data());
  CpuSparse s4 = downsample_set(s2, spec.stem_channels);
  {
    ops::KernelMapParams kp{2, s2.stride, uint32_t(s4.coords.size()), 0};
    std::vector<uint32_t> nbr;
    ops::kernel_map_reference(kp, s4.coords, index(s2), &nbr);
    s4.feats.resize(s4.coords.size() * s4.channels);
    ops::sparse_max_pool_reference({8, s4.channels, 0, 0}, nbr, s2.feats.data(), s4.feats.data());
  }
  std::array<CpuSparse, 4> out;
  const CpuSparse* prev = &s4;
  for (int s = 0; s < 4; ++s) {
    CpuSparse lvl = downsample_set(*prev, spec.channels[s]);
    std::vector<float> x = prev->feats;
    CpuSparse x_set = *prev;
    for (uint32_t b = 0; b < spec.blocks[s]; ++b) {
      const uint32_t c = spec.channels[s];
      std::vector<float> t = conv(src, blk(spec, s, b) + ".conv1", 3, lvl, x_set, x, c, ops::Activation::kRelu, nullptr);
      std::vector<float> identity = x;
      if (b == 0) identity = conv(src, blk(spec, s, b) + ".downsample.0", 1, lvl, x_set, x, c, ops::Activation::kNone, nullptr);
      CpuSparse t_set = lvl;
      t_set.channels = c;
      x = conv(src, blk(spec, s, b) + ".conv2", 3, lvl, t_set, t, c, ops::Activation::kRelu, &identity);
      x_set = t_set;
    }
    lvl.feats = x;
    out[s] = lvl;
    prev = &out[s];
  }
  return out;
}

void add_random_mink_resnet(nets::MapTensorSource& src, const nets::MinkResNetSpec& spec, uint32_t seed) {
  std::mt19937 rng(seed);
  auto he = [](uint32_t fan_in) { return std::sqrt(3.f / float(fan_in)); };
  put(src, spec.prefix + ".conv1.kernel", {27, spec.in_channels, spec.stem_channels}, rng, he(27 * spec.in_channels) * 20.f);
  put(src, spec.prefix + ".norm1.weight", {spec.stem_channels}, rng, 0.5f, 1.f);
  put(src, spec.prefix + ".norm1.bias", {spec.stem_channels}, rng, 0.5f);
  uint32_t cin = spec.stem_channels;
  for (int s = 0; s < 4; ++s) {
    const uint32_t c = spec.channels[s];
    for (uint32_t b = 0; b < spec.blocks[s]; ++b) {
      put(src, blk(spec, s, b) + ".conv1.kernel", {27, cin, c}, rng, he(27 * cin) * 2.f);
      put(src, blk(spec, s, b) + ".conv1.bias", {c}, rng, 0.2f);
      put(src, blk(spec, s, b) + ".conv2.kernel", {27, c, c}, rng, he(27 * c) * 2.f);
      put(src, blk(spec, s, b) + ".conv2.bias", {c}, rng, 0.2f);
      if (b == 0) {
        put(src, blk(spec, s, b) + ".downsample.0.kernel", {1, cin, c}, rng, he(cin));
        put(src, blk(spec, s, b) + ".downsample.0.bias", {c}, rng, 0.2f);
      }
      cin = c;
    }
  }
}

}  // namespace ep::test
