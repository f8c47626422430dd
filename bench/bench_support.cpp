#include "bench_support.h"

#include <sys/resource.h>
#include <thread>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>

#include "embodied/vk/graph.h"

namespace ep::bench {
namespace {

struct Device {
  std::unique_ptr<vk::Context> ctx;
  std::unique_ptr<vk::KernelCache> kernels;
};

Device& shared() {
  static Device d = [] {
    Device dev;
    auto ctx = vk::Context::create(vk::options_from_environment());
    if (!ctx) {
      std::fprintf(stderr, "benchmark: no Vulkan device: %s\n", ctx.status().message());
      std::exit(1);
    }
    dev.ctx = std::move(ctx).value();
    std::fprintf(stderr, "benchmark device: %s\n", dev.ctx->device_name().c_str());
    dev.kernels = std::move(vk::KernelCache::create(*dev.ctx)).value();
    return dev;
  }();
  return d;
}

}  // namespace

vk::Context& device() { return *shared().ctx; }
vk::KernelCache& kernels() { return *shared().kernels; }

double fma_peak_gflops() {
  // The FMA-bound probe of shaders/bench_lab.comp (bench_fma_peak: 8 unrolled steps of 3
  // independent vec4 FMAs per iteration), timed by process CPU time per core, as the conv
  // figures: robust to other load on the machine.
  static double peak = [] {
    vk::GraphBuilder g(device(), kernels());
    const uint32_t groups = 256, iterations = 2048;
    vk::TensorId d = g.tensor("d", 65536, vk::MemoryCategory::kState);
    vk::TensorId out = g.tensor("out", groups * 64 * 16, vk::MemoryCategory::kState);
    const uint32_t push[2] = {iterations, 0};
    const vk::Arg args[] = {vk::in(d, 65536), vk::in(d, 65536), vk::out(out, groups * 64 * 16)};
    Status s = g.dispatch("bench_fma_peak", {}, args, push, sizeof(push), {groups, 1, 1});
    auto graph = g.build();
    if (!s.is_ok() || !graph) return 0.0;
    (void)(*graph)->run(0);  // compiles the pipeline
    double best = 1e30;
    const double cores = std::max(1u, std::thread::hardware_concurrency());
    for (int r = 0; r < 3; ++r) {
      const double c0 = process_cpu_seconds();
      (void)(*graph)->run(0);
      best = std::min(best, (process_cpu_seconds() - c0) / cores);
    }
    return double(groups) * 64 * iterations * 8 * 3 * 4 * 2 / best * 1e-9;
  }();
  return peak;
}

double process_cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

void report_flops(benchmark::State& state, double flops, double cpu_seconds) {
  state.counters["GFLOP/s"] = benchmark::Counter(flops * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  const double cores = std::max(1u, std::thread::hardware_concurrency());
  if (cpu_seconds > 0 && state.iterations() > 0) {
    state.counters["cpu_GFLOP/s"] = flops * 1e-9 * double(state.iterations()) / cpu_seconds * cores;
  }
  state.counters["peak_GFLOP/s"] = fma_peak_gflops();
}

bool time_built_graph(benchmark::State& state, vk::GraphBuilder& g, double flops_per_iteration) {
  auto graph = g.build();
  if (!graph) {
    state.SkipWithError(graph.status().message());
    return false;
  }
  (void)(*graph)->run(0);
  const double cpu0 = process_cpu_seconds();
  for (auto _ : state) {
    if (!(*graph)->run(0).is_ok()) {
      state.SkipWithError("run");
      return false;
    }
  }
  report_flops(state, flops_per_iteration, process_cpu_seconds() - cpu0);
  return true;
}

}  // namespace ep::bench
