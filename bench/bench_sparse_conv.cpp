// Sparse convolution GFLOP/s at MinkResNet34 / FCAF3D shapes on the chosen device, beside the
// measured FMA peak, through texel buffers and storage buffers, fused and gather-GEMM-scatter
// (and the automatic choice between them), in the same process; and the head's generative
// transposed convolutions (8 children per row) at the rows a full-width continuous frame gives
// them, the automatic kernel beside the plain 2 x 2 storage-buffer one
// (--benchmark_filter=generative_conv).
// Run: EP_VK_DEVICE=llvmpipe build/bench/bench_sparse_conv [EP_BENCH_ALL_TILES=1]
// [EP_BENCH_SPARSE_PROBES=1: the gather-GEMM kernel's probes, see register_all]
//
// The kernel map is made on the host: each of the 27 taps present with probability 0.4 (about
// the neighbour count of a surface-like voxel set), neighbours within +-2000 rows (the locality
// of rows inserted in point order). Flops count present taps only.
#include <benchmark/benchmark.h>

#include <array>
#include <cmath>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "bench_support.h"
#include "embodied/ops/generative_conv.h"
#include "embodied/ops/kernel_map.h"
#include "embodied/ops/sparse_conv.h"

namespace ep::bench {
namespace {

struct Layer {
  const char* name;
  uint32_t rows, cin, cout;
  bool children = false;  // the kernel map of generated children (children_map) instead of random taps
};

// Full-width levels: the backbone's stages (rows fall with each stride) and the head's 128.
const Layer kLayers[] = {
    {"stage1_64_64_60k", 60000, 64, 64},    {"stage2_128_128_30k", 30000, 128, 128},
    {"stage3_256_256_10k", 10000, 256, 256}, {"stage4_512_512_3k", 3000, 512, 512},
    {"head_128_128_60k", 60000, 128, 128},
    // A full-width continuous frame's head level 0 (stride 8): about 21k generated children and
    // 20k kept rows at 128 channels, level 1's 2.6k children at 256 (children maps).
    {"head_l0_children_128_128_21k", 21000, 128, 128, true},
    {"head_l1_children_256_256_2.6k", 2624, 256, 256, true},
};

// The kernel map of a generated head level: 2 x 2 x 2 children of parents on a wavy surface (a
// floor-like height field at the parents' stride), rows parent-major as the generative
// convolution writes them, neighbours looked up by coordinate. `rows` is rounded to whole
// parents. Returns the present taps.
uint64_t children_map(uint32_t rows, std::vector<uint32_t>& nbr) {
  const uint32_t parents = rows / 8, side = static_cast<uint32_t>(std::sqrt(double(parents))) + 1;
  std::map<std::array<int, 3>, uint32_t> at;
  std::vector<std::array<int, 3>> coords;
  for (uint32_t n = 0; n < parents; ++n) {
    const int px = int(n % side), py = int(n / side);
    const int pz = int(std::floor(4.0 * std::sin(px / 6.0) + 3.0 * std::cos(py / 9.0)));
    for (int k = 0; k < 8; ++k) {
      const std::array<int, 3> c{2 * px + (k & 1), 2 * py + ((k >> 1) & 1), 2 * pz + (k >> 2)};
      at.emplace(c, uint32_t(coords.size()));
      coords.push_back(c);
    }
  }
  nbr.assign(coords.size() * 27, ops::kNoRow);
  uint64_t taps = 0;
  for (size_t r = 0; r < coords.size(); ++r) {
    for (int k = 0; k < 27; ++k) {
      const std::array<int, 3> q{coords[r][0] + k % 3 - 1, coords[r][1] + (k / 3) % 3 - 1, coords[r][2] + k / 9 - 1};
      auto it = at.find(q);
      if (it != at.end()) nbr[r * 27 + k] = it->second, ++taps;
    }
  }
  return taps;
}

void BM_SparseConv(benchmark::State& state, Layer l, ops::SparseConvTile tile, bool texel,
                   ops::SparseConvParams::Algorithm algorithm, std::string probe) {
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
  p.gemm_kernel_suffix = probe;
  std::mt19937 rng(7);
  std::bernoulli_distribution present(0.4);
  std::uniform_int_distribution<int> near(-2000, 2000);
  std::vector<uint32_t> nbr(size_t(l.rows) * 27);
  uint64_t taps = 0;
  if (l.children) {
    taps = children_map(l.rows, nbr);
    l.rows = p.out_capacity = static_cast<uint32_t>(nbr.size() / 27);
  }
  for (uint32_t r = 0; r < l.rows && !l.children; ++r) {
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
  if (!time_built_graph(state, g, 2.0 * double(taps) * l.cin * l.cout)) return;
  const ops::SparseConvTile t = ops::sparse_conv_tile(p);
  state.counters["rows_x"] = t.rows;
  state.counters["ocv"] = t.ocv;
  state.counters["taps_per_row"] = double(taps) / l.rows;
  state.counters["gather_gemm"] = ops::sparse_conv_algorithm(p) == ops::SparseConvParams::Algorithm::kGatherGemm;
}

// The FCAF3D head's up_block generative convolutions, full width, continuous mode (rows of the
// level above as a 7scenes frame gives them: 2624, 328, 41).
const Layer kGenerativeLayers[] = {
    {"up1_256_128_2624", 2624, 256, 128}, {"up2_512_256_328", 328, 512, 256}, {"up3_1024_512_41", 41, 1024, 512}};

void BM_GenerativeConv(benchmark::State& state, Layer l, bool plain) {
  ops::GenerativeConvParams p{l.cin, l.cout, ops::Activation::kElu, l.rows, 0, 1, 16, 0, 2};
  if (plain) {
    p.tile_rows = p.tile_ocv = 2;
    p.texel = p.shared_weights = false;
  }
  std::vector<float> w(size_t(8) * l.cin * l.cout, 0.01f), b(l.cout, 0.f);
  std::vector<float> pw(ops::generative_conv_packed_weight_floats(p)), pb(ops::generative_conv_packed_bias_floats(p));
  if (!ops::pack_generative_conv_weights(p, w.data(), b.data(), pw, pb).is_ok()) return state.SkipWithError("pack");
  const uint32_t counts_init[4] = {l.rows, 0, 0, 0};
  vk::GraphBuilder g(device(), kernels());
  auto x = g.tensor("x", ops::sparse_feature_bytes(l.rows, l.cin), vk::MemoryCategory::kState);
  auto coords = g.tensor("coords", uint64_t(l.rows) * 16, vk::MemoryCategory::kState);
  auto wt = g.tensor("w", pw.size() * 4, vk::MemoryCategory::kWeights, pw.data());
  auto bt = g.tensor("b", pb.size() * 4, vk::MemoryCategory::kWeights, pb.data());
  auto y = g.tensor("y", ops::sparse_feature_bytes(8 * l.rows, l.cout), vk::MemoryCategory::kState);
  auto child_coords = g.tensor("child coords", uint64_t(8) * l.rows * 16, vk::MemoryCategory::kState);
  auto counts = g.tensor("counts", 16, vk::MemoryCategory::kState, counts_init);
  Status st = ops::record_generative_conv(g, p, x, coords, wt, bt, y, child_coords, counts);
  if (!st.is_ok()) return state.SkipWithError(st.message());
  if (!time_built_graph(state, g, 2.0 * 8 * double(l.rows) * l.cin * l.cout)) return;
  const ops::GenerativeConvTile t = ops::generative_conv_tile(p);
  state.counters["rows_x"] = t.rows;
  state.counters["ocv"] = t.ocv;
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
          benchmark::RegisterBenchmark(name.c_str(), BM_SparseConv, l, t, texel == 1, a, std::string())
              ->Unit(benchmark::kMillisecond)->MinTime(0.5)->UseRealTime();
        }
      }
    }
    // EP_BENCH_SPARSE_PROBES=1: the gather-GEMM kernel at 4 x 8 beside its probes without texel
    // reads (probe1) and without weight shuffles too (probe2): what each costs.
    if (!std::getenv("EP_BENCH_SPARSE_PROBES")) continue;
    for (const char* probe : {"", "_probe1", "_probe2"}) {
      const std::string name = std::string("sparse_conv/") + l.name + "/gather_gemm/tile4x8/texel" + probe;
      benchmark::RegisterBenchmark(name.c_str(), BM_SparseConv, l, ops::SparseConvTile{4, 8}, true,
                                   ops::SparseConvParams::Algorithm::kGatherGemm, std::string(probe))
          ->Unit(benchmark::kMillisecond)->MinTime(0.5)->UseRealTime();
    }
  }
  for (const Layer& l : kGenerativeLayers) {
    for (bool plain : {false, true}) {
      std::string name = std::string("generative_conv/") + l.name + (plain ? "/plain_2x2_ssbo" : "/auto");
      benchmark::RegisterBenchmark(name.c_str(), BM_GenerativeConv, l, plain)
          ->Unit(benchmark::kMillisecond)->MinTime(0.5)->UseRealTime();
    }
  }
  return 0;
}
const int kRegistered = register_all();

}  // namespace
}  // namespace ep::bench

BENCHMARK_MAIN();
