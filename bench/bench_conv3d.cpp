// Dense 3D convolution GFLOP/s at occupancy-neck shapes (3x3x3, the official 40 x 40 x 16 grid
// and its two coarser levels, channels reduced so that one run takes seconds), beside the
// measured FMA peak, with the input read through a texel buffer or a storage buffer, fp32 and
// fp16 weights, in one process. Run: EP_VK_DEVICE=llvmpipe build/bench/bench_conv3d
#include <benchmark/benchmark.h>

#include <string>
#include <vector>

#include "bench_support.h"
#include "embodied/ops/conv3d.h"
#include "embodied/ops/half.h"

namespace ep::bench {
namespace {

struct Layer {
  const char* name;
  uint32_t c, x, y, z;
};

const Layer kLayers[] = {
    {"level0_c128_40x40x16", 128, 40, 40, 16},
    {"level1_c256_20x20x8", 256, 20, 20, 8},
    {"level2_c512_10x10x4", 512, 10, 10, 4},
};

void BM_Conv3d(benchmark::State& state, Layer l, bool texel, bool fp16) {
  ops::Conv3dShape s;
  s.cin = s.cout = l.c;
  s.x = l.x, s.y = l.y, s.z = l.z;
  s.kernel = 3, s.stride = 1, s.pad = 1;
  ops::Conv3dOptions opt;
  opt.act = ops::Activation::kRelu;
  opt.fp16_weights = fp16;
  opt.texel = texel;
  const ops::Conv3dTile t = ops::conv3d_tile(s, opt);
  std::vector<float> w(size_t(s.cout) * s.cin * 27, 0.01f), b(s.cout, 0.f);
  std::vector<float> pw(uint64_t(ops::conv3d_blocks(s, t)) * ops::conv3d_block_floats(s, t));
  std::vector<float> pb(ops::conv3d_packed_bias_floats(s, t));
  if (!ops::pack_conv3d_weights(s, t, w.data(), b.data(), pw, pb).is_ok()) return state.SkipWithError("pack");
  auto chunks = ops::conv3d_chunks(s, t, fp16, device().limits().max_storage_buffer_range);
  if (!chunks) return state.SkipWithError(chunks.status().message());
  vk::GraphBuilder g(device(), kernels());
  auto x = g.tensor("x", ops::conv3d_input_bytes(s), vk::MemoryCategory::kState);
  auto bt = g.tensor("b", pb.size() * 4, vk::MemoryCategory::kWeights, pb.data());
  auto y = g.tensor("y", ops::conv3d_output_bytes(s), vk::MemoryCategory::kState);
  std::vector<std::vector<float>> data;
  std::vector<vk::View> wv;
  const uint64_t block_floats = ops::conv3d_block_floats(s, t);
  for (size_t i = 0; i < chunks->size(); ++i) {
    const float* src = pw.data() + chunks->first[i] * block_floats;
    const uint64_t n = chunks->count[i] * block_floats;
    if (fp16) {
      std::vector<float> halves(n / 2);
      ops::floats_to_halves(src, n, reinterpret_cast<uint16_t*>(halves.data()));
      data.push_back(std::move(halves));
    } else {
      data.emplace_back(src, src + n);
    }
  }
  for (auto& d : data) wv.push_back(g.tensor("w", d.size() * 4, vk::MemoryCategory::kWeights, d.data()));
  Status st = ops::record_conv3d(g, s, opt, *chunks, x, wv, bt, {}, y);
  if (!st.is_ok()) return state.SkipWithError(st.message());
  auto graph = g.build();
  if (!graph) return state.SkipWithError(graph.status().message());
  (void)(*graph)->run(0);
  const double cpu0 = process_cpu_seconds();
  for (auto _ : state) {
    if (!(*graph)->run(0).is_ok()) return state.SkipWithError("run");
  }
  report_flops(state, 2.0 * s.macs(), process_cpu_seconds() - cpu0);
  state.counters["texel"] = ops::conv3d_texel_input(device().limits(), device().features(), s, opt, 0);
}

int register_all() {
  for (const Layer& l : kLayers) {
    for (int fp16 = 0; fp16 <= 1; ++fp16) {
      for (int texel = 1; texel >= 0; --texel) {
        std::string name = std::string("conv3d/") + l.name + (fp16 ? "/f16w" : "/f32w") + (texel ? "/texel" : "/ssbo");
        benchmark::RegisterBenchmark(name.c_str(), BM_Conv3d, l, texel == 1, fp16 == 1)
            ->Unit(benchmark::kMillisecond)->MinTime(0.5)->UseRealTime();
      }
    }
  }
  return 0;
}
const int kRegistered = register_all();

}  // namespace
}  // namespace ep::bench

BENCHMARK_MAIN();
