// Shared pieces of the benchmark binaries: the device (EP_VK_DEVICE chooses; lavapipe when
// forced) and the measured arithmetic peak, so every figure can be printed next to it.
#pragma once

#include <benchmark/benchmark.h>

#include "embodied/vk/context.h"
#include "embodied/vk/graph.h"
#include "embodied/vk/kernel_cache.h"

namespace ep::bench {

vk::Context& device();
vk::KernelCache& kernels();

// GFLOP/s of an FMA-bound shader on this device, measured once per process.
double fma_peak_gflops();

// Process CPU seconds (all threads: lavapipe runs the shaders on its own worker threads).
double process_cpu_seconds();

// Adds GFLOP/s counters (flops per iteration) beside the measured peak: by wall time, and by
// process CPU time per core (less sensitive to other load on the machine).
void report_flops(benchmark::State& state, double flops_per_iteration, double cpu_seconds);

// Builds what `g` recorded, runs it once (pipelines compile at their first dispatch), then times
// segment 0 per iteration and reports `flops_per_iteration` as report_flops does. A failed build
// or run skips the benchmark with its error; false then.
bool time_built_graph(benchmark::State& state, vk::GraphBuilder& g, double flops_per_iteration);

}  // namespace ep::bench
