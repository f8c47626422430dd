// Sparse convolution GFLOP/s at MinkResNet34 / FCAF3D shapes on the chosen device, beside the
// measured FMA peak, through texel buffers and storage buffers, fused and gather-GEMM-scatter
// (and the automatic choice between them), in the same process.
// Run: EP_VK_DEVICE=llvmpipe build/bench/bench_sparse_conv [EP_BENCH_ALL_TILES=1]
//
// The kernel map is made on the host: each of the 27 taps present with probability 0.4 (about
// the neighbour count of a surface-like voxel set), neighbours within +-2000 rows (the locality
// of rows inserted in point order). Flops count present taps only.
#include <benchmark/benchmark.h>

#include <random>
#include <string>
#include <vector>

#include "bench_support.h"
#include "embodied/ops/kernel_map.h"
#include "embodied/ops/sparse_conv.h"

namespace ep::bench {
namespace {

struct Layer {
  const char* name;
  uint32_t rows, cin, cout;
};

// Full-width levels: the backbone's stages (rows fall with each stride) and the head's 128.
const Layer kLayers[] = {
    {"stage1_64_64_60k", 60000, 64, 64},    {"stage2_128_128_30k", 30000, 128, 128},
    {"stage3_256_256_10k", 10000, 256, 256}, {"stage4_512_512_3k", 3000, 512, 512},
    {"head_128_128_60k", 60000, 128, 128},
};

void BM_SparseConv(benchmark::State& state, Layer l, ops::SparseConvTile tile, bool texel,
                   ops::SparseConvParams::Algorithm algorithm) {
  ops::SparseConvParams p;
  p.volume = 27;
  p.cin = l.cin;
  p.cout = l.cout;
  p.act = ops::Activation::kRelu;
  p.out_capacity = l.rows;
  p.out_count_index = 0;
  p.tile = tile;
  p.texel = texel;
  p.algorithm = algorithm;
  std::mt19937 rng(7);
  std::bernoulli_distribution present(0.4);
  std::uniform_int_distribution<int> near(-2000, 2000);
  std::vector<uint32_t> nbr(size_t(l.rows) * 27);
  uint64_t taps = 0;
  for (uint32_t r = 0; r < l.rows; ++r) {
    for (uint32_t k = 0; k < 27; ++k) {
      const int src = int(r) + near(rng);
      const bool ok = k == 13 || (present(rng) && src >= 0 && src < int(l.rows));
      nbr[size_t(r) * 27 + k] = ok ? (k == 13 ? r : uint32_t(src)) : ops::kNoRow;
      taps += ok;
    }
  }
  std::vector<float> w(size_t(27) * l.cin * l.cout, 0.01f), b(l.cout, 0.f);
  std::vector<float> pw(ops::sparse_conv_packed_weight_floats(p)), pb(ops::sparse_conv_packed_bias_floats(p));
  if (!ops::pack_sparse_conv_weights(p, w.data(), b.data(), pw, pb).is_ok()) return state.SkipWithError("pack");
  uint32_t count = l.rows;
  vk::GraphBuilder g(device(), kernels());
  auto x = g.tensor("x", ops::sparse_feature_bytes(l.rows, l.cin), vk::MemoryCategory::kState);
  auto tn = g.tensor("nbr", nbr.size() * 4, vk::MemoryCategory::kState, nbr.data());
  auto wt = g.tensor("w", pw.size() * 4, vk::MemoryCategory::kWeights, pw.data());
  auto bt = g.tensor("b", pb.size() * 4, vk::MemoryCategory::kWeights, pb.data());
  auto y = g.tensor("y", ops::sparse_feature_bytes(l.rows, l.cout), vk::MemoryCategory::kState);
  auto counts = g.tensor("counts", 16, vk::MemoryCategory::kState, &count);
  Status st = ops::record_sparse_conv(g, p, x, tn, wt, bt, {}, y, counts);
  if (!st.is_ok()) return state.SkipWithError(st.message());
  auto graph = g.build();
  if (!graph) return state.SkipWithError(graph.status().message());
  (void)(*graph)->run(0);
  const double cpu0 = process_cpu_seconds();
  for (auto _ : state) {
    if (!(*graph)->run(0).is_ok()) return state.SkipWithError("run");
  }
  report_flops(state, 2.0 * double(taps) * l.cin * l.cout, process_cpu_seconds() - cpu0);
  const ops::SparseConvTile t = ops::sparse_conv_tile(p);
  state.counters["rows_x"] = t.rows;
  state.counters["ocv"] = t.ocv;
  state.counters["taps_per_row"] = double(taps) / l.rows;
  state.counters["gather_gemm"] = ops::sparse_conv_algorithm(p) == ops::SparseConvParams::Algorithm::kGatherGemm;
}

// EP_BENCH_ALL_TILES=1: every tile; otherwise the automatic one. Both read paths each time.
const ops::SparseConvTile kVariants[] = {{0, 0}, {2, 2}, {4, 1}, {1, 4}, {2, 4}, {2, 8}, {1, 8}, {4, 4}, {4, 8}};

int register_all() {
  const bool all = std::getenv("EP_BENCH_ALL_TILES") != nullptr;
  for (const Layer& l : kLayers) {
    for (const ops::SparseConvTile& t : kVariants) {
      if (!all && t.rows) continue;
      for (int texel = 1; texel >= 0; --texel) {
        using A = ops::SparseConvParams::Algorithm;
        for (A a : {A::kFused, A::kGatherGemm, A::kAuto}) {
          const char* an = a == A::kFused ? "/fused" : a == A::kGatherGemm ? "/gather_gemm" : "/auto";
          std::string name = std::string("sparse_conv/") + l.name + an + "/tile" + std::to_string(t.rows) + "x" +
                             std::to_string(t.ocv) + (texel ? "/texel" : "/ssbo");
          benchmark::RegisterBenchmark(name.c_str(), BM_SparseConv, l, t, texel == 1, a)
              ->Unit(benchmark::kMillisecond)->MinTime(0.5)->UseRealTime();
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
