// Conv2d GFLOP/s at ResNet50 layer shapes (480x480 input) on the chosen device, beside the
// measured FMA peak; Winograd is counted by the direct convolution's FLOPs (so its figure is the
// direct rate it stands for). The 3x3 stride-1 layers run every algorithm (direct, F(2x2),
// F(4x4)) in the same process, the strided ones the direct kernel and the gathered GEMM. Run: EP_VK_DEVICE=llvmpipe build/bench/bench_conv2d
#include <benchmark/benchmark.h>

#include <vector>

#include "bench_support.h"
#include "embodied/ops/conv2d.h"

namespace ep::bench {
namespace {

struct Layer {
  const char* name;
  uint32_t cin, hw, cout, k, stride;
};

// Full-width ResNet50 shapes at 480x480 (stem and one of each bottleneck conv per stage).
const Layer kLayers[] = {
    {"stem7x7_3_64_480", 3, 480, 64, 7, 2},   {"l1_1x1_64_64_120", 64, 120, 64, 1, 1},
    {"l1_3x3_64_64_120", 64, 120, 64, 3, 1},  {"l1_1x1_64_256_120", 64, 120, 256, 1, 1},
    {"l2_3x3s2_128_120", 128, 120, 128, 3, 2}, {"l2_1x1_512_128_60", 512, 60, 128, 1, 1},
    {"l3_3x3s2_256_60", 256, 60, 256, 3, 2},  {"l4_3x3s2_512_30", 512, 30, 512, 3, 2},
    {"l2_1x1s2_256_512_120", 256, 120, 512, 1, 2},
    {"l3_3x3_256_30", 256, 30, 256, 3, 1},    {"l3_1x1_256_1024_30", 256, 30, 1024, 1, 1},
    {"l4_3x3_512_15", 512, 15, 512, 3, 1},    {"l4_1x1_2048_512_15", 2048, 15, 512, 1, 1},
    // Narrow 3x3s (detection's base-16 ResNet, the tiny test models): where Winograd starts to pay.
    {"d1_3x3_16_120", 16, 120, 16, 3, 1},     {"d2_3x3_32_60", 32, 60, 32, 3, 1},
    {"t_3x3_8_60", 8, 60, 8, 3, 1},
    {"d2_3x3s2_32_120", 32, 120, 32, 3, 2},  {"d3_3x3s2_64_60", 64, 60, 64, 3, 2},
};

void BM_Conv2d(benchmark::State& state, Layer l, ops::Conv2dTile tile, bool texel, bool shared, ops::Conv2dAlgorithm a) {
  ops::Conv2dShape s;
  s.cin = l.cin; s.height = s.width = l.hw; s.cout = l.cout;
  s.kernel_h = s.kernel_w = l.k; s.stride = l.stride; s.pad_h = s.pad_w = l.k / 2;
  ops::Conv2dOptions opt{ops::Activation::kRelu, false, tile, shared, texel, a};
  const ops::Conv2dTile t = ops::conv2d_tile(s, opt);
  std::vector<float> w(size_t(s.cout) * s.cin * l.k * l.k, 0.01f), b(s.cout, 0.f);
  std::vector<float> pw(ops::conv2d_packed_weight_floats(s, opt)), pb(ops::conv2d_packed_bias_floats(s, opt));
  if (!ops::pack_conv2d_weights(s, opt, w.data(), b.data(), pw, pb).is_ok()) return state.SkipWithError("pack");
  vk::GraphBuilder g(device(), kernels());
  auto x = g.tensor("x", ops::conv2d_input_bytes(s), vk::MemoryCategory::kState);
  auto wt = g.tensor("w", pw.size() * 4, vk::MemoryCategory::kWeights, pw.data());
  auto bt = g.tensor("b", pb.size() * 4, vk::MemoryCategory::kWeights, pb.data());
  auto y = g.tensor("y", ops::conv2d_output_bytes(s), vk::MemoryCategory::kState);
  Status st = ops::record_conv2d(g, s, opt, x, wt, bt, {}, y);
  if (!st.is_ok()) return state.SkipWithError(st.message());
  if (!time_built_graph(state, g, 2.0 * s.cout * s.cin * l.k * l.k * s.out_height() * s.out_width())) return;
  state.counters["px"] = t.px;
  state.counters["ocv"] = t.ocv;
  state.counters["texel"] = ops::conv2d_texel_path(device().limits(), device().features(), s, opt, 0, 0);
  state.counters["winograd"] = a == ops::Conv2dAlgorithm::kWinograd4 ? 4 : a == ops::Conv2dAlgorithm::kWinograd2 ? 2 : 0;
  state.counters["gather"] = a == ops::Conv2dAlgorithm::kGatherGemm;
}

const char* algorithm_suffix(ops::Conv2dAlgorithm a) {
  switch (a) {
    case ops::Conv2dAlgorithm::kWinograd4: return "/winograd4";
    case ops::Conv2dAlgorithm::kWinograd2: return "/winograd2";
    case ops::Conv2dAlgorithm::kGatherGemm: return "/gather";
    default: return "/direct";
  }
}

// Tiles with both read paths, then the texel-only ones (8x2, 4x4).
const ops::Conv2dTile kVariants[] = {{0, 0}, {4, 2}, {2, 4}, {4, 1}, {2, 2}, {1, 4}, {8, 1}, {8, 2}, {4, 4}, {2, 8}};

// EP_BENCH_ALL_TILES=1: every tile, texel and storage-buffer reads, shuffled and plain weights;
// otherwise the automatic tile with both read paths. Every algorithm the layer allows.
int register_all() {
  const bool all = std::getenv("EP_BENCH_ALL_TILES") != nullptr;
  for (const Layer& l : kLayers) {
    const bool winograd = l.k == 3 && l.stride == 1;
    for (ops::Conv2dAlgorithm a : {ops::Conv2dAlgorithm::kDirect, ops::Conv2dAlgorithm::kWinograd2, ops::Conv2dAlgorithm::kWinograd4,
                                   ops::Conv2dAlgorithm::kGatherGemm}) {
      const bool gather = a == ops::Conv2dAlgorithm::kGatherGemm;
      if ((a == ops::Conv2dAlgorithm::kWinograd2 || a == ops::Conv2dAlgorithm::kWinograd4) && !winograd) continue;
      if (gather && l.stride == 1) continue;
      for (const ops::Conv2dTile& t : kVariants) {
        if (!all && t.px) continue;
        const bool texel_only = (t.px == 8 && t.ocv == 2) || (t.px == 4 && t.ocv == 4);
        for (int texel = 1; texel >= 0; --texel) {
          if (!texel && texel_only) continue;
          for (int shared = 1; shared >= (all ? 0 : 1); --shared) {
            std::string name = std::string("conv2d/") + l.name + algorithm_suffix(a) + "/tile" + std::to_string(t.px) + "x" +
                               std::to_string(t.ocv) + (texel ? "/texel" : "/ssbo") + (shared ? "" : "/plain");
            benchmark::RegisterBenchmark(name.c_str(), BM_Conv2d, l, t, texel == 1, shared == 1, a)
                ->Unit(benchmark::kMillisecond)->MinTime(0.5)->UseRealTime();
          }
        }
      }
    }
  }
  return 0;
}
const int kRegistered = register_all();

}  // namespace
}  // namespace ep::bench

BENCHMARK_MAIN();
