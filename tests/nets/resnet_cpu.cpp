#include "resnet_cpu.h"

#include <cmath>
#include <limits>
#include <random>
#include <string>

#include "embodied/ops/conv2d.h"
#include "embodied/ops/upsample_add.h"

namespace ep::test {
namespace {

CpuMap conv(const nets::TensorSource& src, const std::string& prefix, const CpuMap& x, uint32_t k, uint32_t stride,
            bool relu, const CpuMap* residual) {
  auto w = src.get(prefix + ".weight");
  auto b = src.get(prefix + ".bias");
  ops::Conv2dShape s;
  s.cin = x.c; s.height = x.h; s.width = x.w; s.cout = static_cast<uint32_t>(w->shape[0]);
  s.kernel_h = s.kernel_w = k; s.stride = stride; s.pad_h = s.pad_w = k / 2;
  CpuMap out{s.cout, s.out_height(), s.out_width(), {}};
  out.data.resize(size_t(out.c) * out.h * out.w);
  ops::Conv2dOptions opt{relu ? ops::Activation::kRelu : ops::Activation::kNone, residual != nullptr, {}};
  ops::conv2d_reference(s, opt, x.data.data(), w->data.data(), b ? b->data.data() : nullptr,
                        residual ? residual->data.data() : nullptr, out.data.data());
  return out;
}

CpuMap max_pool(const CpuMap& x) {
  CpuMap out{x.c, (x.h + 2 - 3) / 2 + 1, (x.w + 2 - 3) / 2 + 1, {}};
  out.data.resize(size_t(out.c) * out.h * out.w);
  for (uint32_t c = 0; c < x.c; ++c)
    for (uint32_t oy = 0; oy < out.h; ++oy)
      for (uint32_t ox = 0; ox < out.w; ++ox) {
        float m = -std::numeric_limits<float>::infinity();
        for (int dy = 0; dy < 3; ++dy)
          for (int dx = 0; dx < 3; ++dx) {
            const int y = int(oy) * 2 - 1 + dy, xx = int(ox) * 2 - 1 + dx;
            if (y >= 0 && y < int(x.h) && xx >= 0 && xx < int(x.w)) m = std::max(m, x.data[(size_t(c) * x.h + y) * x.w + xx]);
          }
        out.data[(size_t(c) * out.h + oy) * out.w + ox] = m;
      }
  return out;
}

std::string block(const nets::ResNetSpec& spec, int s, uint32_t b) {
  return spec.prefix + ".layer" + std::to_string(s + 1) + "." + std::to_string(b);
}

void put_random(nets::MapTensorSource& src, const std::string& name, std::vector<uint64_t> shape, std::mt19937& rng,
                float scale) {
  size_t n = 1;
  for (uint64_t d : shape) n *= d;
  std::uniform_real_distribution<float> u(-scale, scale);
  std::vector<float> v(n);
  for (float& x : v) x = u(rng);
  src.put(name, std::move(shape), std::move(v));
}

void put_conv(nets::MapTensorSource& src, const std::string& prefix, uint32_t cout, uint32_t cin, uint32_t k,
              std::mt19937& rng) {
  // He-like scale keeps activations O(1) through the depth.
  put_random(src, prefix + ".weight", {cout, cin, k, k}, rng, std::sqrt(3.f / float(cin * k * k)));
  put_random(src, prefix + ".bias", {cout}, rng, 0.1f);
}

}  // namespace

std::array<CpuMap, 4> resnet_cpu(const nets::TensorSource& src, const nets::ResNetSpec& spec, const CpuMap& image) {
  CpuMap x = max_pool(conv(src, spec.prefix + ".conv1", image, 7, 2, true, nullptr));
  std::array<CpuMap, 4> out;
  for (int s = 0; s < 4; ++s) {
    for (uint32_t b = 0; b < spec.blocks[s]; ++b) {
      const uint32_t stride = (b == 0 && s > 0) ? 2 : 1;
      CpuMap t1 = conv(src, block(spec, s, b) + ".conv1", x, 1, 1, true, nullptr);
      CpuMap t2 = conv(src, block(spec, s, b) + ".conv2", t1, 3, stride, true, nullptr);
      CpuMap id = src.has(block(spec, s, b) + ".downsample.0.weight")
                      ? conv(src, block(spec, s, b) + ".downsample.0", x, 1, stride, false, nullptr)
                      : x;
      x = conv(src, block(spec, s, b) + ".conv3", t2, 1, 1, true, &id);
    }
    out[s] = x;
  }
  return out;
}

CpuMap fpn_p2_cpu(const nets::TensorSource& src, const std::array<CpuMap, 4>& levels, const char* prefix) {
  std::array<CpuMap, 4> lat;
  for (int i = 0; i < 4; ++i) lat[i] = conv(src, std::string(prefix) + ".lateral_convs." + std::to_string(i) + ".conv", levels[i], 1, 1, false, nullptr);
  for (int i = 2; i >= 0; --i) {
    const CpuMap& coarse = lat[i + 1];
    for (uint32_t c = 0; c < lat[i].c; ++c)
      for (uint32_t y = 0; y < lat[i].h; ++y)
        for (uint32_t x = 0; x < lat[i].w; ++x) {
          const uint32_t sy = ops::nearest_source_index(y, coarse.h, lat[i].h);
          const uint32_t sx = ops::nearest_source_index(x, coarse.w, lat[i].w);
          lat[i].data[(size_t(c) * lat[i].h + y) * lat[i].w + x] += coarse.data[(size_t(c) * coarse.h + sy) * coarse.w + sx];
        }
  }
  return conv(src, std::string(prefix) + ".fpn_convs.0.conv", lat[0], 3, 1, false, nullptr);
}

void add_random_resnet(nets::MapTensorSource& src, const nets::ResNetSpec& spec, uint32_t seed) {
  std::mt19937 rng(seed);
  put_conv(src, spec.prefix + ".conv1", spec.stem_channels, 3, 7, rng);
  uint32_t cin = spec.stem_channels;
  for (int s = 0; s < 4; ++s) {
    const uint32_t p = spec.planes[s];
    for (uint32_t b = 0; b < spec.blocks[s]; ++b) {
      put_conv(src, block(spec, s, b) + ".conv1", p, cin, 1, rng);
      put_conv(src, block(spec, s, b) + ".conv2", p, p, 3, rng);
      put_conv(src, block(spec, s, b) + ".conv3", 4 * p, p, 1, rng);
      if (b == 0) put_conv(src, block(spec, s, b) + ".downsample.0", 4 * p, cin, 1, rng);
      cin = 4 * p;
    }
  }
}

void add_random_fpn(nets::MapTensorSource& src, const nets::ResNetSpec& spec, uint32_t channels, uint32_t seed) {
  std::mt19937 rng(seed);
  for (int i = 0; i < 4; ++i) put_conv(src, "neck.lateral_convs." + std::to_string(i) + ".conv", channels, 4 * spec.planes[i], 1, rng);
  put_conv(src, "neck.fpn_convs.0.conv", channels, channels, 3, rng);
}

}  // namespace ep::test
