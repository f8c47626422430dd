// Dense 3D convolution GFLOP/s at occupancy-neck shapes (3x3x3, the official 40 x 40 x 16 grid
// and its two coarser levels, the stride-2 and transposed layers; channels reduced so that one
// run takes seconds), beside the measured FMA peak: the direct op with texel or storage-buffer
// reads, the Winograd path (ops/winograd3d) at the stride-1 shapes and the implicit GEMM
// (ops/conv3d_gemm) at the stride-2 and transposed ones, fp32 and fp16 weights, in
// one process. Run: EP_VK_DEVICE=llvmpipe build/bench/bench_conv3d (EP_BENCH_ALL_TILES=1: every
// Winograd GEMM tile; EP_BENCH_WINOGRAD_STAGE=input|gemm|output: that stage alone;
// EP_BENCH_FULL_WIDTH=1: also the official widths, seconds per iteration, under `full/`;
// EP_BENCH_WINOGRAD_PROBES=1: beside the chosen GEMM tiles, their probes without texel reads
// (`probe1`) and without weight shuffles too (`probe2`), the GEMM stage alone: what each costs).
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <string>
#include <vector>

#include "bench_support.h"
#include "embodied/ops/conv3d.h"
#include "embodied/ops/conv3d_gemm.h"
#include "embodied/ops/half.h"
#include "embodied/ops/winograd3d.h"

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
// The official neck widths (IndoorImVoxelNeck: 768, 1536, 3072 channels).
const Layer kFullLayers[] = {
    {"level0_c768_40x40x16", 768, 40, 40, 16},
    {"level1_c1536_20x20x8", 1536, 20, 20, 8},
    {"level2_c3072_10x10x4", 3072, 10, 10, 4},
};

// The stride-2 first convolutions of levels 1 and 2 and the up blocks' transposed ones (the
// direct op and the implicit GEMM), at the same reduced widths.
struct Strided {
  const char* name;
  ops::Conv3dShape s;
};
// Each weight chunk's floats (or, with fp16, its halves packed two to a float) as its own buffer.
std::vector<std::vector<float>> chunk_data(const std::vector<float>& packed, const ops::Conv3dChunks& chunks,
                                           uint64_t block_floats, bool fp16) {
  std::vector<std::vector<float>> out;
  for (size_t i = 0; i < chunks.size(); ++i) {
    const float* src = packed.data() + chunks.first[i] * block_floats;
    const uint64_t n = chunks.count[i] * block_floats;
    if (fp16) {
      std::vector<float> halves(n / 2);
      ops::floats_to_halves(src, n, reinterpret_cast<uint16_t*>(halves.data()));
      out.push_back(std::move(halves));
    } else {
      out.emplace_back(src, src + n);
    }
  }
  return out;
}

ops::Conv3dShape strided(uint32_t cin, uint32_t x, uint32_t y, uint32_t z, uint32_t cout, uint32_t kernel = 3) {
  ops::Conv3dShape s;
  s.cin = cin, s.x = x, s.y = y, s.z = z, s.cout = cout, s.kernel = kernel, s.stride = 2, s.pad = kernel / 2;
  return s;
}
const Strided kStrided[] = {
    {"down1_s2_c128_256_40x40x16", strided(128, 40, 40, 16, 256)},
    {"down2_s2_c256_512_20x20x8", strided(256, 20, 20, 8, 512)},
    {"up1_t2_c256_128_20x20x8", ops::conv_transpose3d_shape(256, 20, 20, 8, 128)},
};
const Strided kFullStrided[] = {
    {"down1_s2_c768_1536_40x40x16", strided(768, 40, 40, 16, 1536)},
    {"down2_s2_c1536_3072_20x20x8", strided(1536, 20, 20, 8, 3072)},
    {"short1_k1s2_c768_1536_40x40x16", strided(768, 40, 40, 16, 1536, 1)},
    {"short2_k1s2_c1536_3072_20x20x8", strided(1536, 20, 20, 8, 3072, 1)},
    {"up1_t2_c1536_768_20x20x8", ops::conv_transpose3d_shape(1536, 20, 20, 8, 768)},
    {"up2_t2_c3072_1536_10x10x4", ops::conv_transpose3d_shape(3072, 10, 10, 4, 1536)},
};

ops::Conv3dShape cube(Layer l) {
  ops::Conv3dShape s;
  s.cin = s.cout = l.c;
  s.x = l.x, s.y = l.y, s.z = l.z;
  s.kernel = 3, s.stride = 1, s.pad = 1;
  return s;
}

// The op's tensors: input and output volumes, the packed bias, one weight tensor per chunk
// (their host data must outlive the graph's build).
struct VolumeTensors {
  vk::View x, b, y;
  std::vector<vk::View> w;
};
VolumeTensors volume_tensors(vk::GraphBuilder& g, const ops::Conv3dShape& s, std::vector<float>& pb,
                             std::vector<std::vector<float>>& weights) {
  VolumeTensors t;
  t.x = g.tensor("x", ops::conv3d_input_bytes(s), vk::MemoryCategory::kState);
  t.b = g.tensor("b", pb.size() * 4, vk::MemoryCategory::kWeights, pb.data());
  t.y = g.tensor("y", ops::conv3d_output_bytes(s), vk::MemoryCategory::kState);
  for (auto& d : weights) t.w.push_back(g.tensor("w", d.size() * 4, vk::MemoryCategory::kWeights, d.data()));
  return t;
}

// Times what `g` recorded (bench_support's time_built_graph); flops are the direct
// convolution's whatever the algorithm.
void time_volume_graph(benchmark::State& state, vk::GraphBuilder& g, const ops::Conv3dShape& s) {
  time_built_graph(state, g, 2.0 * s.macs());
}

void BM_Conv3d(benchmark::State& state, ops::Conv3dShape s, bool texel, bool fp16) {
  ops::Conv3dOptions opt;
  opt.act = ops::Activation::kRelu;
  opt.fp16_weights = fp16;
  opt.texel = texel;
  const ops::Conv3dTile t = ops::conv3d_tile(s, opt);
  std::vector<float> w(size_t(s.cout) * s.cin * s.taps(), 0.01f), b(s.cout, 0.f);
  std::vector<float> pw(uint64_t(ops::conv3d_blocks(s, t)) * ops::conv3d_block_floats(s, t));
  std::vector<float> pb(ops::conv3d_packed_bias_floats(s, t));
  if (!ops::pack_conv3d_weights(s, t, w.data(), b.data(), pw, pb).is_ok()) return state.SkipWithError("pack");
  auto chunks = ops::conv3d_chunks(s, t, fp16, device().limits().max_storage_buffer_range);
  if (!chunks) return state.SkipWithError(chunks.status().message());
  vk::GraphBuilder g(device(), kernels());
  std::vector<std::vector<float>> data = chunk_data(pw, *chunks, ops::conv3d_block_floats(s, t), fp16);
  const VolumeTensors v = volume_tensors(g, s, pb, data);
  Status st = ops::record_conv3d(g, s, opt, *chunks, v.x, v.w, v.b, {}, v.y);
  if (!st.is_ok()) return state.SkipWithError(st.message());
  time_volume_graph(state, g, s);
  state.counters["texel"] = ops::conv3d_texel_reads(device().limits(), device().features(), s, opt, 0);
}

// The Winograd path at the same shape: flops counted as the direct convolution's.
// probe: "" (the kernel), "_probe1" or "_probe2", the GEMM stage alone (gemm_only).
void BM_Winograd3d(benchmark::State& state, Layer l, bool fp16, ops::Winograd3dTile tile, bool gemm_only,
                   std::string probe) {
  const ops::Conv3dShape s = cube(l);
  ops::Conv3dOptions opt;
  opt.act = ops::Activation::kRelu;
  auto plan = ops::plan_winograd3d(device().limits(), device().features(), s, fp16, tile);
  if (!plan) return state.SkipWithError(plan.status().message());
  std::vector<float> w(size_t(s.cout) * s.cin * 27, 0.01f), b(s.cout, 0.f);
  std::vector<float> pw(plan->packed_floats()), pb(plan->packed_bias_floats());
  if (!ops::pack_winograd3d_weights(*plan, w.data(), 0, plan->blocks, pw).is_ok() ||
      !ops::pack_winograd3d_bias(*plan, b.data(), pb).is_ok()) {
    return state.SkipWithError("pack");
  }
  vk::GraphBuilder g(device(), kernels());
  std::vector<std::vector<float>> data = chunk_data(pw, plan->chunks, plan->block_floats(), fp16);
  const VolumeTensors vt = volume_tensors(g, s, pb, data);
  // EP_BENCH_WINOGRAD_STAGE=input|gemm|output times that stage alone (flops still the direct op's).
  const char* stage = std::getenv("EP_BENCH_WINOGRAD_STAGE");
  const std::string only = gemm_only ? "gemm" : stage ? stage : "";
  Status st;
  if (only.empty()) {
    st = ops::record_winograd3d(g, *plan, opt, vt.x, vt.w, vt.b, {}, vt.y);
  } else {
    auto v = g.tensor("v", plan->v_bytes(), vk::MemoryCategory::kState);
    auto m = g.tensor("m", plan->m_bytes(), vk::MemoryCategory::kState);
    st = only == "input" ? ops::record_winograd3d_input(g, *plan, vt.x, v)
         : only == "gemm" ? ops::record_winograd3d_gemm(g, *plan, v, vt.w, m, probe)
                          : ops::record_winograd3d_output(g, *plan, opt, m, vt.b, {}, vt.y);
  }
  if (!st.is_ok()) return state.SkipWithError(st.message());
  time_volume_graph(state, g, s);
}

void register_winograd(const std::string& prefix, const Layer& l, bool all_tiles, double min_time) {
  for (int fp16 = 0; fp16 <= 1; ++fp16) {
    std::vector<ops::Winograd3dTile> tiles = {{}};
    if (all_tiles) tiles.assign(ops::winograd3d_tiles().begin(), ops::winograd3d_tiles().end());
    for (ops::Winograd3dTile t : tiles) {
      std::string name = prefix + "winograd3d/" + l.name + (fp16 ? "/f16w" : "/f32w");
      if (t.nt) name += "/nt" + std::to_string(t.nt) + "_mo" + std::to_string(t.mo);
      benchmark::RegisterBenchmark(name.c_str(), BM_Winograd3d, l, fp16 == 1, t, false, std::string())
          ->Unit(benchmark::kMillisecond)->MinTime(min_time)->UseRealTime();
    }
  }
  if (!std::getenv("EP_BENCH_WINOGRAD_PROBES")) return;
  // The probes exist for the two chosen tiles, fp32 weights (bench_winograd3d_probe.shaders.cmake).
  for (ops::Winograd3dTile t : {ops::Winograd3dTile{2, 4}, ops::Winograd3dTile{1, 8}}) {
    const std::string tile = "/nt" + std::to_string(t.nt) + "_mo" + std::to_string(t.mo);
    benchmark::RegisterBenchmark((prefix + "winograd3d/" + l.name + "/f32w" + tile + "/gemm").c_str(), BM_Winograd3d,
                                 l, false, t, true, std::string())
        ->Unit(benchmark::kMillisecond)->MinTime(min_time)->UseRealTime();
    for (const char* probe : {"_probe1", "_probe2"}) {
      benchmark::RegisterBenchmark((prefix + "winograd3d/" + l.name + "/f32w" + tile + "/gemm" + probe).c_str(),
                                   BM_Winograd3d, l, false, t, true, std::string(probe))
          ->Unit(benchmark::kMillisecond)->MinTime(min_time)->UseRealTime();
    }
  }
}

void register_direct(const std::string& prefix, const char* name, const ops::Conv3dShape& s, double min_time) {
  for (int fp16 = 0; fp16 <= 1; ++fp16) {
    for (int texel = 1; texel >= 0; --texel) {
      const std::string full = prefix + "conv3d/" + name + (fp16 ? "/f16w" : "/f32w") + (texel ? "/texel" : "/ssbo");
      benchmark::RegisterBenchmark(full.c_str(), BM_Conv3d, s, texel == 1, fp16 == 1)
          ->Unit(benchmark::kMillisecond)->MinTime(min_time)->UseRealTime();
    }
  }
}

// The strided or transposed convolution's implicit GEMM (ops/conv3d_gemm) at the same shape.
void BM_Conv3dGemm(benchmark::State& state, ops::Conv3dShape s, bool fp16, ops::Winograd3dTile tile) {
  ops::Conv3dOptions opt;
  opt.act = ops::Activation::kRelu;
  auto plan = ops::plan_conv3d_gemm(device().limits(), device().features(), s, fp16, tile);
  if (!plan) return state.SkipWithError(plan.status().message());
  std::vector<float> w(size_t(s.cout) * s.cin * s.taps(), 0.01f), b(s.cout, 0.f);
  std::vector<float> pw(plan->packed_floats()), pb(plan->packed_bias_floats());
  if (!ops::pack_conv3d_gemm_weights(*plan, w.data(), 0, plan->blocks, pw).is_ok() ||
      !ops::pack_winograd3d_bias(*plan, b.data(), pb).is_ok()) {
    return state.SkipWithError("pack");
  }
  vk::GraphBuilder g(device(), kernels());
  std::vector<std::vector<float>> data = chunk_data(pw, plan->chunks, plan->block_floats(), fp16);
  const VolumeTensors vt = volume_tensors(g, s, pb, data);
  Status st = ops::record_conv3d_gemm(g, *plan, opt, vt.x, vt.w, vt.b, {}, vt.y);
  if (!st.is_ok()) return state.SkipWithError(st.message());
  time_volume_graph(state, g, s);
}

void register_gemm(const std::string& prefix, const Strided& l, bool all_tiles, double min_time) {
  if (!ops::conv3d_gemm_shape(l.s)) return;
  for (int fp16 = 0; fp16 <= 1; ++fp16) {
    std::vector<ops::Winograd3dTile> tiles = {{}};
    if (all_tiles) tiles.assign(ops::conv3d_gemm_tiles().begin(), ops::conv3d_gemm_tiles().end());
    for (ops::Winograd3dTile t : tiles) {
      std::string name = prefix + "conv3d_gemm/" + l.name + (fp16 ? "/f16w" : "/f32w");
      if (t.nt) name += "/nt" + std::to_string(t.nt) + "_mo" + std::to_string(t.mo);
      benchmark::RegisterBenchmark(name.c_str(), BM_Conv3dGemm, l.s, fp16 == 1, t)
          ->Unit(benchmark::kMillisecond)->MinTime(min_time)->UseRealTime();
    }
  }
}

int register_all() {
  const bool all_tiles = std::getenv("EP_BENCH_ALL_TILES") != nullptr;
  for (const Layer& l : kLayers) register_winograd("", l, all_tiles, 0.5);
  for (const Strided& l : kStrided) register_direct("", l.name, l.s, 0.5);
  for (const Strided& l : kStrided) register_gemm("", l, all_tiles, 0.5);
  for (const Layer& l : kLayers) register_direct("", l.name, cube(l), 0.5);
  if (std::getenv("EP_BENCH_FULL_WIDTH") != nullptr) {
    for (const Layer& l : kFullLayers) register_winograd("full/", l, all_tiles, 0.01);
    for (const Strided& l : kFullStrided) register_direct("full/", l.name, l.s, 0.01);
    for (const Strided& l : kFullStrided) register_gemm("full/", l, all_tiles, 0.01);
  }
  return 0;
}
const int kRegistered = register_all();

}  // namespace
}  // namespace ep::bench

BENCHMARK_MAIN();
