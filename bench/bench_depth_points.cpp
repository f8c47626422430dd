// Depth to points per frame (640x480, ops/depth_points) on the chosen device: host writes of the
// depth image and the parameter block, then the recorded flag / scan / unprojection passes.
// Run: EP_VK_DEVICE=llvmpipe build/bench/bench_depth_points
#include <benchmark/benchmark.h>

#include <random>
#include <string>
#include <vector>

#include "bench_support.h"
#include "embodied/ops/depth_points.h"

namespace ep::bench {
namespace {

constexpr uint32_t kW = 640, kH = 480;

// A tilted plane 0.8 .. 4.5 m with 15% holes and a few 65535 markers (like a 7-Scenes frame).
std::vector<uint16_t> synthetic_depth() {
  std::mt19937 rng(1);
  std::uniform_int_distribution<int> kind(0, 99);
  std::vector<uint16_t> d(kW * kH);
  for (uint32_t v = 0; v < kH; ++v) {
    for (uint32_t u = 0; u < kW; ++u) {
      const int k = kind(rng);
      d[v * kW + u] = k < 15 ? 0 : k < 17 ? 65535 : static_cast<uint16_t>(800 + u * 4 + v * 2);
    }
  }
  return d;
}

void BM_DepthPoints(benchmark::State& state, uint32_t budget, ops::DepthPointsVariant variant, bool int64_index) {
  const ops::DepthPointsConfig cfg{kW, kH, budget, variant, int64_index};
  if (variant == ops::DepthPointsVariant::kExactF64 && !device().features().float64) {
    return state.SkipWithError("no float64");
  }
  vk::GraphBuilder g(device(), kernels());
  auto depth = g.tensor("depth", ops::depth_points_depth_bytes(cfg), vk::MemoryCategory::kStaging);
  auto params = g.tensor("params", ops::depth_points_param_bytes(), vk::MemoryCategory::kStaging);
  auto counts = g.tensor("counts", 16, vk::MemoryCategory::kState);
  auto points = g.tensor("points", ops::depth_points_output_bytes(cfg), vk::MemoryCategory::kState);
  ops::DepthPointsScratch s{
      g.tensor("chunk counts", ops::DepthPointsScratch::chunk_bytes(cfg), vk::MemoryCategory::kActivations),
      g.tensor("prefix", ops::DepthPointsScratch::chunk_bytes(cfg), vk::MemoryCategory::kActivations),
      g.tensor("blocks", ops::DepthPointsScratch::scan_block_bytes(cfg), vk::MemoryCategory::kActivations)};
  g.begin_stage("depth_points");
  Status st = ops::record_depth_points(g, cfg, depth, params, s, points, counts, {0, 1, 2});
  if (!st.is_ok()) return state.SkipWithError(st.message());
  auto graph = g.build();
  if (!graph) return state.SkipWithError(graph.status().message());

  const std::vector<uint16_t> pixels = synthetic_depth();
  ops::DepthFrame f;
  f.width = kW;
  f.height = kH;
  f.fx = 585, f.fy = 585, f.cx = 320, f.cy = 240;
  f.invalid_raw = 65535;
  f.budget = budget;
  double gpu_ms = 0;
  const double cpu0 = process_cpu_seconds();
  for (auto _ : state) {
    ops::DepthPointsParamBlock block;
    if (!ops::encode_depth_frame(cfg, f, &block).is_ok()) return state.SkipWithError("encode");
    if (!(*graph)->write(depth, pixels.data(), pixels.size() * 2).is_ok()) return state.SkipWithError("write");
    if (!(*graph)->write(params, &block, sizeof(block)).is_ok()) return state.SkipWithError("write");
    if (!(*graph)->run(0).is_ok()) return state.SkipWithError("run");
    if (!(*graph)->timings().empty()) gpu_ms += (*graph)->timings()[0].gpu_ms;
  }
  uint32_t c[3] = {};
  (void)(*graph)->download(counts, c, sizeof(c));
  state.counters["valid"] = c[1];
  state.counters["points"] = c[2];
  state.counters["gpu_ms"] = gpu_ms / double(state.iterations());
  state.counters["cpu_ms"] = (process_cpu_seconds() - cpu0) * 1e3 / double(state.iterations());  // all threads
}

int register_all() {
  struct V {
    const char* name;
    ops::DepthPointsVariant variant;
    bool int64_index;
  };
  const V variants[] = {{"exact", ops::DepthPointsVariant::kExactF64, true},
                        {"exact_i32", ops::DepthPointsVariant::kExactF64, false},
                        {"f32", ops::DepthPointsVariant::kFloat32, true}};
  for (uint32_t budget : {10000u, kW * kH}) {
    for (const V& v : variants) {
      const std::string name = "depth_points/640x480/budget" + std::to_string(budget) + "/" + v.name;
      benchmark::RegisterBenchmark(name.c_str(), BM_DepthPoints, budget, v.variant, v.int64_index)
          ->Unit(benchmark::kMillisecond)
          ->MinTime(0.5)
          ->UseRealTime();
    }
  }
  return 0;
}
const int kRegistered = register_all();

}  // namespace
}  // namespace ep::bench

BENCHMARK_MAIN();
