// The two encoders of the Perceptron on the chosen device, per block and total: ResNet50 at base
// widths 16 (detection) and 64 (full width, occupancy) at 224x224 and 480x480, and MinkResNet34
// (64..512) on a given set of voxels. Per-block times come from GPU timestamps (one timed stage
// per block, the reference's hook names), totals from the wall clock of a whole submission.
// Weights are seeded random (timing does not depend on values).
//
//   EP_VK_DEVICE=llvmpipe bench_encoders [--repeat R] [--voxels COORDS.npy] [--only resnet|mink]
//                                         [--json FILE]
// COORDS.npy: int32 N x 3 voxel coordinates (bench/run_encoders.sh writes the reference's).
// The FMA peak of the device is measured in the same process and printed beside the figures.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "bench_support.h"
#include "embodied/io/npy.h"
#include "embodied/nets/mink_resnet.h"
#include "embodied/nets/resnet.h"
#include "nets/mink_cpu.h"
#include "nets/resnet_cpu.h"

namespace ep::bench {
namespace {

using Clock = std::chrono::steady_clock;

struct Run {
  std::string name;
  double total_ms = 0;        // median wall time of one submission
  double cpu_ms = 0;          // median process CPU time of one submission / cores (as the FMA peak)
  double stage_sum_ms = 0;    // sum of the per-block medians
  double total_macs = 0;      // 0 when unknown
  uint64_t activation_bytes = 0;  // planned activation memory (aliased)
  std::vector<std::pair<std::string, double>> blocks;  // median ms per block
  std::vector<std::pair<std::string, double>> macs;    // per block, when known
};

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

// Runs segment 0 of `graph` once (pipelines compile at first use), then `repeat` times.
Status time_graph(vk::Graph& graph, int repeat, Run* run) {
  EP_RETURN_IF_ERROR(graph.run(0));
  std::vector<double> totals, cpu;
  std::vector<std::vector<double>> stages(graph.timings().size());
  const double cores = std::max(1u, std::thread::hardware_concurrency());
  for (int r = 0; r < repeat; ++r) {
    const auto t0 = Clock::now();
    const double c0 = process_cpu_seconds();
    EP_RETURN_IF_ERROR(graph.run(0));
    cpu.push_back((process_cpu_seconds() - c0) / cores * 1e3);
    totals.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    for (size_t i = 0; i < stages.size(); ++i) stages[i].push_back(graph.timings()[i].gpu_ms);
  }
  vk::write_profile_report(graph.profile_report(), stderr);  // EP_PROFILE_DISPATCHES
  run->total_ms = median(totals);
  run->cpu_ms = median(cpu);
  for (size_t i = 0; i < stages.size(); ++i) {
    const double ms = median(stages[i]);
    run->blocks.push_back({graph.timings()[i].name, ms});
    run->stage_sum_ms += ms;
  }
  return Status::ok();
}

Expected<Run> bench_resnet(uint32_t base, uint32_t size, int repeat) {
  nets::ResNetSpec spec;
  spec.stem_channels = base;
  spec.planes = {base, 2 * base, 4 * base, 8 * base};
  spec.height = spec.width = size;
  nets::MapTensorSource src;
  test::add_random_resnet(src, spec, 1);
  vk::GraphBuilder g(device(), kernels());
  nets::WeightStore store;
  EP_ASSIGN_OR_RETURN(nets::ResNet net, nets::ResNet::load(g, store, src, spec));
  net.set_block_stages(true);
  vk::TensorId in = g.tensor("image", net.input_bytes(), vk::MemoryCategory::kState);
  EP_ASSIGN_OR_RETURN(auto maps, net.record(g, in));
  (void)maps;
  EP_ASSIGN_OR_RETURN(auto graph, g.build());
  store.release();
  Run run;
  run.name = "resnet50 base " + std::to_string(base) + " at " + std::to_string(size) + "x" + std::to_string(size);
  run.macs = net.block_macs();
  run.total_macs = net.macs();
  run.activation_bytes = graph->footprint().bytes[static_cast<int>(vk::MemoryCategory::kActivations)];
  EP_RETURN_IF_ERROR(time_graph(*graph, repeat, &run));
  return run;
}

Expected<Run> bench_mink(const std::vector<int32_t>& coords, uint32_t n, int repeat) {
  nets::MinkResNetSpec spec;  // the official 64..512 widths, blocks 3/4/6/3
  const uint32_t cap = n + 64;
  spec.capacity = cap;
  spec.level_capacity = nets::level_capacities(cap, 0.01f, 400.f);
  nets::MapTensorSource src;
  test::add_random_mink_resnet(src, spec, 2);
  vk::GraphBuilder g(device(), kernels());
  nets::WeightStore store;
  nets::CountSlots slots;
  nets::SparseTensor in;
  in.channels = 3;
  in.capacity = cap;
  in.count_index = slots.take();
  const uint32_t overflow = slots.take();
  std::vector<int32_t> c4(size_t(cap) * 4, 0);
  std::vector<float> f4(size_t(cap) * 4, 0.f);
  for (uint32_t i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) {
      c4[i * 4 + k] = coords[i * 3 + k];
      f4[i * 4 + k] = float(coords[i * 3 + k]) * 0.01f;
    }
  }
  in.coords = g.tensor("input coords", c4.size() * 4, vk::MemoryCategory::kState, c4.data());
  in.feats = g.tensor("input feats", f4.size() * 4, vk::MemoryCategory::kState, f4.data());
  in.table = nets::make_voxel_table(g, "input", ops::voxel_table_slots(cap, cap), vk::MemoryCategory::kState);
  EP_ASSIGN_OR_RETURN(nets::MinkResNet net, nets::MinkResNet::load(g, store, src, spec, slots));
  net.set_block_stages(true);
  std::vector<uint32_t> counts(slots.size() + 16, 0);
  counts[in.count_index] = n;
  vk::TensorId tc = g.tensor("counts", counts.size() * 4, vk::MemoryCategory::kState, counts.data());
  g.begin_stage("input table");
  EP_RETURN_IF_ERROR(ops::record_index_rows(g, in.coords, cap, in.table, tc, in.count_index, overflow));
  EP_RETURN_IF_ERROR(net.record(g, in, tc));
  EP_ASSIGN_OR_RETURN(auto graph, g.build());
  store.release();
  Run run;
  run.name = "minkresnet34 (64..512) on " + std::to_string(n) + " voxels";
  // The counts of every set are rewritten per run from the input set; the input count stays.
  EP_RETURN_IF_ERROR(time_graph(*graph, repeat, &run));
  std::vector<uint32_t> after(counts.size());
  EP_RETURN_IF_ERROR(graph->download(tc, after.data(), after.size() * 4));
  if (after[overflow]) std::fprintf(stderr, "warning: %u input rows did not fit the table\n", after[overflow]);
  return run;
}

void print(const Run& r, double peak) {
  std::printf("%s: %.1f ms total (wall, one submission); blocks sum %.1f ms", r.name.c_str(), r.total_ms, r.stage_sum_ms);
  if (r.total_macs > 0) {
    const double gflops = 2e-6 * r.total_macs / r.total_ms;
    const double cpu_gflops = r.cpu_ms > 0 ? 2e-6 * r.total_macs / r.cpu_ms : 0.0;
    std::printf("; %.2f GMAC, %.1f GFLOP/s (%.0f%% of the %.0f GFLOP/s FMA peak); by CPU time (as the peak, robust to "
                "other load): %.1f ms, %.1f GFLOP/s (%.0f%%)",
                r.total_macs * 1e-9, gflops, 100.0 * gflops / peak, peak, r.cpu_ms, cpu_gflops, 100.0 * cpu_gflops / peak);
  }
  if (r.activation_bytes) std::printf("; activations %.2f MiB planned", r.activation_bytes / 1048576.0);
  std::printf("\n");
  for (const auto& [name, ms] : r.blocks) {
    std::printf("  %-12s %9.2f ms", name.c_str(), ms);
    for (const auto& [n, m] : r.macs) {
      if (n == name && ms > 0) std::printf("  %8.1f GFLOP/s", 2e-6 * m / ms);
    }
    std::printf("\n");
  }
}

Status write_json(const std::string& path, const std::vector<Run>& runs, double peak, int repeat) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) return Status::error(StatusCode::kIoError, "cannot write '%s'", path.c_str());
  std::fprintf(f, "{\"device\": \"%s\", \"fma_peak_gflops\": %.3f, \"repeat\": %d, \"runs\": [", device().device_name().c_str(),
               peak, repeat);
  for (size_t i = 0; i < runs.size(); ++i) {
    const Run& r = runs[i];
    std::fprintf(f, "%s\n {\"name\": \"%s\", \"total_ms\": %.4f, \"cpu_ms\": %.4f, \"blocks_sum_ms\": %.4f, \"total_macs\": %.0f, \"layers_ms\": {",
                 i ? "," : "", r.name.c_str(), r.total_ms, r.cpu_ms, r.stage_sum_ms, r.total_macs);
    for (size_t j = 0; j < r.blocks.size(); ++j)
      std::fprintf(f, "%s\"%s\": %.4f", j ? ", " : "", r.blocks[j].first.c_str(), r.blocks[j].second);
    std::fprintf(f, "}, \"macs\": {");
    for (size_t j = 0; j < r.macs.size(); ++j) std::fprintf(f, "%s\"%s\": %.0f", j ? ", " : "", r.macs[j].first.c_str(), r.macs[j].second);
    std::fprintf(f, "}}");
  }
  std::fprintf(f, "\n]}\n");
  return std::fclose(f) == 0 ? Status::ok() : Status::error(StatusCode::kIoError, "writing '%s' failed", path.c_str());
}

int main_impl(int argc, char** argv) {
  int repeat = 3;
  std::string voxels, only, json;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) {
      std::fprintf(stderr, "usage: bench_encoders [--repeat R] [--voxels COORDS.npy] [--only resnet|mink] [--json FILE]\n");
      return 2;
    }
    if (a == "--repeat") repeat = std::max(1, std::atoi(argv[++i]));
    else if (a == "--voxels") voxels = argv[++i];
    else if (a == "--only") only = argv[++i];
    else if (a == "--json") json = argv[++i];
    else {
      std::fprintf(stderr, "bench_encoders: unknown option '%s'\n", a.c_str());
      return 2;
    }
  }
  const double peak = fma_peak_gflops();
  std::printf("device %s, FMA peak %.1f GFLOP/s, median of %d runs\n", device().device_name().c_str(), peak, repeat);
  std::vector<Run> runs;
  if (only != "mink") {
    for (uint32_t base : {16u, 64u}) {
      for (uint32_t size : {224u, 480u}) {
        auto r = bench_resnet(base, size, repeat);
        if (!r) {
          std::fprintf(stderr, "resnet50 base %u at %u: %s\n", base, size, r.status().message());
          return 1;
        }
        print(*r, peak);
        runs.push_back(std::move(r).value());
      }
    }
  }
  if (only != "resnet") {
    if (voxels.empty()) {
      std::fprintf(stderr, "bench_encoders: MinkResNet34 needs --voxels COORDS.npy (or --only resnet)\n");
      return 2;
    }
    auto a = io::read_npy(voxels);
    if (!a || a->header.type != io::NpyType::kInt32 || a->header.shape.size() != 2 || a->header.shape[1] != 3) {
      std::fprintf(stderr, "bench_encoders: %s must be an int32 N x 3 array\n", voxels.c_str());
      return 1;
    }
    const uint32_t n = static_cast<uint32_t>(a->header.shape[0]);
    std::vector<int32_t> coords(size_t(n) * 3);
    std::memcpy(coords.data(), a->data.data(), coords.size() * 4);
    auto r = bench_mink(coords, n, repeat);
    if (!r) {
      std::fprintf(stderr, "minkresnet34: %s\n", r.status().message());
      return 1;
    }
    print(*r, peak);
    runs.push_back(std::move(r).value());
  }
  if (!json.empty()) {
    if (Status s = write_json(json, runs, peak, repeat); !s.is_ok()) {
      std::fprintf(stderr, "%s\n", s.message());
      return 1;
    }
  }
  return 0;
}

}  // namespace
}  // namespace ep::bench

int main(int argc, char** argv) { return ep::bench::main_impl(argc, argv); }
