// Matmul benchmarks on the Vulkan device (the best one, or EP_VK_DEVICE=llvmpipe for lavapipe),
// with the measurements behind the shader's design (docs/lavapipe-performance.md):
//   FmaPeak             an FMA-bound shader: the arithmetic peak the GFLOP/s figures compare with;
//   Load/<mode>         vec4 loads per second inside a loop, by kind (SSBO, UBO, shared) and
//                       address (uniform across the workgroup or per invocation);
//   LoadStraight/<mode> the same without a loop around the loads;
//   LoadWide/<mode>     a vec4 per lane read as one vec4, as two 64-bit words or through a
//                       texel buffer (texelFetch, per lane or uniform);
//   Matmul/M/K/N/...    the op at the networks' sizes, fp32 and fp16 weights, with the FMA peak
//                       measured right beside it and its share of it;
//   MatmulTile/...      register tiles at one size (best of 3).
// Times are GPU timestamps of one stage per run when the device has them, else wall time.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/ops/matmul.h"
#include "embodied/vk/context.h"
#include "embodied/vk/graph.h"
#include "embodied/vk/kernel_cache.h"

namespace {

using namespace ep;

struct Device {
  std::unique_ptr<vk::Context> ctx;
  std::unique_ptr<vk::KernelCache> kernels;
};

Device& device() {
  static Device d = [] {
    Device dev;
    auto ctx = vk::Context::create(vk::options_from_environment());
    if (!ctx) {
      std::fprintf(stderr, "bench_matmul: no Vulkan device: %s\n", ctx.status().message());
      std::exit(1);
    }
    dev.ctx = std::move(ctx).value();
    auto kc = vk::KernelCache::create(*dev.ctx);
    if (!kc) {
      std::fprintf(stderr, "bench_matmul: %s\n", kc.status().message());
      std::exit(1);
    }
    dev.kernels = std::move(kc).value();
    std::fprintf(stderr, "bench_matmul: device %s\n", dev.ctx->device_name().c_str());
    return dev;
  }();
  return d;
}

// Runs segment 0 of `graph` (one stage) for the benchmark's iterations, with manual timing.
// The first run is untimed: llvmpipe compiles a pipeline's code at its first dispatch. Its
// extra time over a timed run is reported as "first_run_s" (mostly that compilation; set
// MESA_SHADER_CACHE_DISABLE=true to keep Mesa's disk cache from hiding it).
// Returns the mean time of a timed run, in seconds (0 on error).
double run_timed(benchmark::State& state, vk::Graph& graph, double flops_per_run) {
  const auto f0 = std::chrono::steady_clock::now();
  if (Status s = graph.run(0); !s.is_ok()) {
    state.SkipWithError(s.message());
    return 0;
  }
  const double first = std::chrono::duration<double>(std::chrono::steady_clock::now() - f0).count();
  double last = 0, total = 0;
  int64_t runs = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    Status s = graph.run(0);
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!s.is_ok()) {
      state.SkipWithError(s.message());
      return 0;
    }
    const double gpu = graph.timings().empty() ? 0.0 : graph.timings()[0].gpu_ms * 1e-3;
    state.SetIterationTime(gpu > 0 ? gpu : wall);
    total += gpu > 0 ? gpu : wall;
    ++runs;
    last = wall;
  }
  state.counters["first_run_s"] = first - last;
  if (flops_per_run > 0) {
    state.counters["GFLOP/s"] = benchmark::Counter(flops_per_run * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  }
  return runs ? total / runs : 0;
}

#define EP_BENCH_CHECK(expr)                      \
  do {                                            \
    ::ep::Status s_ = (expr);                     \
    if (!s_.is_ok()) {                            \
      state.SkipWithError(s_.message());          \
      return;                                     \
    }                                             \
  } while (0)

// ---- arithmetic peak ----------------------------------------------------------------------

void BM_FmaPeak(benchmark::State& state, const char* shader, int accumulators) {
  const uint32_t groups = 256, iterations = 4096;
  vk::GraphBuilder g(*device().ctx, *device().kernels);
  vk::TensorId d = g.tensor("d", 65536, vk::MemoryCategory::kState);
  vk::TensorId out = g.tensor("out", groups * 64 * 16, vk::MemoryCategory::kState);
  g.begin_stage("fma");
  const uint32_t push[2] = {iterations, 0};
  const vk::Arg args[] = {vk::in(d, 65536), vk::in(d, 65536), vk::out(out, groups * 64 * 16)};
  EP_BENCH_CHECK(g.dispatch(shader, {}, args, push, sizeof(push), {groups, 1, 1}));
  auto graph = g.build();
  if (!graph) return state.SkipWithError(graph.status().message());
  // 8 unrolled steps of `accumulators` vec4 FMAs per iteration, 2 FLOP each.
  run_timed(state, **graph, double(groups) * 64 * iterations * 8 * accumulators * 4 * 2);
}
BENCHMARK_CAPTURE(BM_FmaPeak, acc8, "bench_fma_peak2", 2)->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_FmaPeak, acc12, "bench_fma_peak", 3)->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_FmaPeak, acc16, "bench_fma_peak4", 4)->UseManualTime()->Unit(benchmark::kMillisecond);

// The FMA peak right now: the machine may be shared, so each matmul benchmark measures it next
// to itself and reports its share of it ("peak_GFLOP/s", "pct_of_peak").
double current_peak_gflops() {
  static std::unique_ptr<vk::Graph> graph = [] {
    vk::GraphBuilder g(*device().ctx, *device().kernels);
    vk::TensorId d = g.tensor("d", 65536, vk::MemoryCategory::kState);
    vk::TensorId out = g.tensor("out", 256 * 64 * 16, vk::MemoryCategory::kState);
    g.begin_stage("fma");
    const uint32_t push[2] = {1024, 0};
    const vk::Arg args[] = {vk::in(d, 65536), vk::in(d, 65536), vk::out(out, 256 * 64 * 16)};
    std::unique_ptr<vk::Graph> r;
    if (!g.dispatch("bench_fma_peak", {}, args, push, sizeof(push), {256, 1, 1}).is_ok()) return r;
    auto built = g.build();
    if (built) r = std::move(built).value();
    if (r && !r->run(0).is_ok()) r.reset();  // compiles the pipeline
    return r;
  }();
  if (!graph) return 0;
  double best = 0;
  for (int i = 0; i < 3; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    if (!graph->run(0).is_ok()) return 0;
    double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!graph->timings().empty() && graph->timings()[0].gpu_ms > 0) t = graph->timings()[0].gpu_ms * 1e-3;
    best = std::max(best, 256.0 * 64 * 1024 * 8 * 3 * 4 * 2 / t * 1e-9);
  }
  return best;
}

// ---- load paths ---------------------------------------------------------------------------

void BM_Load(benchmark::State& state, uint32_t mode) {
  const uint32_t groups = 64, iterations = 2048;
  vk::GraphBuilder g(*device().ctx, *device().kernels);
  std::vector<float> init(16384, 1.f);
  vk::TensorId d = g.tensor("d", 65536, vk::MemoryCategory::kState, init.data());
  vk::TensorId out = g.tensor("out", groups * 64 * 16, vk::MemoryCategory::kState);
  g.begin_stage("load");
  const uint32_t push[2] = {iterations, 4095};
  const vk::Arg args[] = {vk::in(d, 65536), vk::in(d, 65536), vk::out(out, groups * 64 * 16)};
  EP_BENCH_CHECK(g.dispatch("bench_load", {mode}, args, push, sizeof(push), {groups, 1, 1}));
  auto graph = g.build();
  if (!graph) return state.SkipWithError(graph.status().message());
  run_timed(state, **graph, 0);
  state.counters["Gload/s"] =
      benchmark::Counter(double(groups) * 64 * iterations * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK_CAPTURE(BM_Load, ssbo_uniform, 0u)->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Load, ssbo_per_lane, 1u)->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Load, ubo_uniform, 2u)->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Load, ubo_per_lane, 3u)->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Load, shared_uniform, 4u)->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Load, shared_per_lane, 5u)->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Load, none, 6u)->UseManualTime()->Unit(benchmark::kMillisecond);

void BM_LoadWide(benchmark::State& state, const char* shader) {
  const uint32_t groups = 64, iterations = 2048;
  vk::GraphBuilder g(*device().ctx, *device().kernels);
  std::vector<float> init(16384, 1.f);
  vk::TensorId d = g.tensor("d", 65536, vk::MemoryCategory::kState, init.data());
  vk::TensorId out = g.tensor("out", groups * 64 * 16, vk::MemoryCategory::kState);
  g.begin_stage("load");
  const uint32_t push[2] = {iterations, 4095};
  const vk::Arg args[] = {vk::in(d, 65536), vk::in(d, 65536), vk::out(out, groups * 64 * 16)};
  EP_BENCH_CHECK(g.dispatch(shader, {}, args, push, sizeof(push), {groups, 1, 1}));
  auto graph = g.build();
  if (!graph) return state.SkipWithError(graph.status().message());
  run_timed(state, **graph, 0);
  state.counters["Gload/s"] =
      benchmark::Counter(double(groups) * 64 * iterations * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK_CAPTURE(BM_LoadWide, vec4, "bench_load_vec4")->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_LoadWide, two_u64, "bench_load_wide64")->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_LoadWide, texel_per_lane, "bench_load_texel_per_lane")->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_LoadWide, texel_uniform, "bench_load_texel_uniform")->UseManualTime()->Unit(benchmark::kMillisecond);

void BM_LoadStraight(benchmark::State& state, const char* shader) {
  const uint32_t groups = 4096;
  vk::GraphBuilder g(*device().ctx, *device().kernels);
  std::vector<float> init(16384, 1.f);
  vk::TensorId d = g.tensor("d", 65536, vk::MemoryCategory::kState, init.data());
  vk::TensorId out = g.tensor("out", groups * 64 * 16, vk::MemoryCategory::kState);
  g.begin_stage("load");
  const uint32_t push[2] = {0, 4095};
  const vk::Arg args[] = {vk::in(d, 65536), vk::in(d, 65536), vk::out(out, groups * 64 * 16)};
  EP_BENCH_CHECK(g.dispatch(shader, {}, args, push, sizeof(push), {groups, 1, 1}));
  auto graph = g.build();
  if (!graph) return state.SkipWithError(graph.status().message());
  run_timed(state, **graph, 0);
  state.counters["Gload/s"] = benchmark::Counter(double(groups) * 64 * 64 * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK_CAPTURE(BM_LoadStraight, ssbo_uniform, "bench_load_straight_uniform")->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_LoadStraight, ssbo_per_lane, "bench_load_straight_per_lane")->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_LoadStraight, ssbo_group_uniform, "bench_load_straight_group")->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_LoadStraight, ssbo_uniform_unroll_attr, "bench_load_unrolled_uniform")->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_LoadStraight, ubo_uniform, "bench_load_straight_ubo_uniform")->UseManualTime()->Unit(benchmark::kMillisecond);

// ---- matmul -------------------------------------------------------------------------------

// Args: M, K, N, W layout (0 [N][K], 1 [K][N]), fp16 weights, the tile (rows, cols4; 0 = default),
// 1 for 32-bit loads only (kLoop on devices without shaderInt64), and the variant
// (ops::MatmulVariant: 0 the profile's choice, 1 loop, 2 subgroup, 3 tiled, 4 tiled fp16).
void BM_Matmul(benchmark::State& state) {
  ops::MatmulParams p;
  p.m = uint32_t(state.range(0)), p.k = uint32_t(state.range(1)), p.n = uint32_t(state.range(2));
  p.w_layout = static_cast<ops::WeightLayout>(state.range(3));
  p.fp16_weights = state.range(4) != 0;
  p.bias = true;
  if (state.range(5)) p.tiling.rows = uint32_t(state.range(5)), p.tiling.cols4 = uint32_t(state.range(6));
  p.tiling.load64 = state.range(7) == 0;
  p.tiling.variant = static_cast<ops::MatmulVariant>(state.range(8));
  state.counters["variant"] = double(ops::matmul_variant(p, device().ctx->profile(), device().ctx->features()));
  vk::GraphBuilder g(*device().ctx, *device().kernels);
  vk::TensorId a = g.tensor("a", p.a_floats() * 4, vk::MemoryCategory::kActivations);
  vk::TensorId w = g.tensor("w", p.w_floats() * 4, vk::MemoryCategory::kState);
  vk::TensorId b = g.tensor("bias", p.bias_floats() * 4, vk::MemoryCategory::kState);
  vk::TensorId out = g.tensor("out", p.o_floats() * 4, vk::MemoryCategory::kActivations);
  g.begin_stage("matmul");
  g.fill(a, 0, p.a_floats() * 4, 0x3c23d70a);  // 0.01f
  EP_BENCH_CHECK(ops::record_matmul(g, p, a, w, b, vk::View(), out));
  auto graph = g.build();
  if (!graph) return state.SkipWithError(graph.status().message());
  const double peak_before = current_peak_gflops();
  const double seconds = run_timed(state, **graph, p.flops());
  const double peak = 0.5 * (peak_before + current_peak_gflops());
  state.counters["peak_GFLOP/s"] = peak;
  if (seconds > 0 && peak > 0) state.counters["pct_of_peak"] = 100.0 * p.flops() * 1e-9 / seconds / peak;
}
// The sizes of the networks: RoBERTa/decoder linears (4096 = 16 prompts x 256 tokens), the FFN
// up-projection, the grounding head, a sparse-conv-like 1x1 over 100k voxels.
// The loop kernel (fp32 and fp16 weights, 64- and 32-bit loads) and the subgroup kernel (fp32);
// the variant the device's profile picks is the last row of each size.
void matmul_sizes(benchmark::internal::Benchmark* b) {
  const std::vector<std::vector<int64_t>> sizes = {
      {4096, 768, 768, 0}, {4096, 768, 3072, 0}, {256, 256, 2048, 0}, {100000, 64, 64, 1}, {32, 768, 768, 0}};
  for (const auto& s : sizes) {
    for (int fp16 : {0, 1}) {
      for (int loads32 : {0, 1}) b->Args({s[0], s[1], s[2], s[3], fp16, 0, 0, loads32, 1});
    }
    b->Args({s[0], s[1], s[2], s[3], 0, 0, 0, 0, 2});
    b->Args({s[0], s[1], s[2], s[3], 0, 0, 0, 0, 0});
  }
}
BENCHMARK(BM_Matmul)->Apply(matmul_sizes)->UseManualTime()->Unit(benchmark::kMillisecond)->MinTime(1.0);
// Register tiles at one size.
void matmul_tiles(benchmark::internal::Benchmark* b) {
  for (auto t : std::vector<std::pair<int, int>>{{4, 2}, {4, 3}, {6, 2}, {8, 1}, {8, 2}, {4, 4}, {2, 4}, {3, 3}, {2, 2}, {8, 3}, {8, 4}, {12, 2}, {16, 2}, {16, 1}}) {
    b->Args({4096, 768, 768, 0, 0, t.first, t.second, 0, 1});
  }
  for (auto t : std::vector<std::pair<int, int>>{{8, 2}, {8, 4}, {16, 2}, {16, 4}}) b->Args({100000, 64, 64, 1, 0, t.first, t.second, 0, 1});
  // The subgroup kernel's compiled tiles.
  for (auto t : std::vector<std::pair<int, int>>{{4, 4}, {2, 8}, {4, 8}, {8, 4}, {4, 2}, {2, 4}, {8, 2}}) {
    b->Args({4096, 768, 768, 0, 0, t.first, t.second, 0, 2});
    b->Args({100000, 64, 64, 1, 0, t.first, t.second, 0, 2});
  }
}
BENCHMARK(BM_Matmul)
    ->Apply(matmul_tiles)
    ->Name("MatmulTile")
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond)
    ->MinTime(0.5)
    ->Repetitions(3)
    ->ComputeStatistics("max", [](const std::vector<double>& v) { return *std::max_element(v.begin(), v.end()); })
    ->ReportAggregatesOnly(true);

}  // namespace

BENCHMARK_MAIN();
