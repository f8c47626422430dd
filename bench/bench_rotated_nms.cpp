// Per-class rotated BEV NMS on the worst-case candidate count: M = 4000 candidates (nms_pre x 4
// levels) x 284 classes, every score above the threshold, so every class sorts and suppresses
// all 4000. Scenes: candidates clustered around objects as a detector proposes them, boxes
// spread uniformly over a room, and one dense pile where most pairs overlap.
#include <benchmark/benchmark.h>

#include <array>
#include <cstdio>
#include <random>
#include <vector>

#include "embodied/perception/rotated_nms.h"

namespace {

using namespace ep::perception;

constexpr uint32_t kCandidates = 4000;
constexpr uint32_t kClasses = 284;

enum class Scene { kClustered, kUniform, kPile };

struct Problem {
  std::vector<float> boxes, scores;
};

Problem make_problem(Scene scene, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0, 1);
  Problem p;
  p.boxes.resize(size_t(kCandidates) * 9);
  p.scores.resize(size_t(kCandidates) * kClasses);
  std::vector<std::array<float, 5>> objects(100);
  for (auto& o : objects) o = {10 * u(rng), 10 * u(rng), 0.2f + 1.8f * u(rng), 0.2f + 1.8f * u(rng), 6.28f * u(rng)};
  for (uint32_t i = 0; i < kCandidates; ++i) {
    float* b = &p.boxes[size_t(i) * 9];
    if (scene == Scene::kUniform) {
      const float box[9] = {10 * u(rng), 10 * u(rng), u(rng), 0.2f + 1.8f * u(rng), 0.2f + 1.8f * u(rng), 1, 6.28f * u(rng), 0, 0};
      std::copy(box, box + 9, b);
    } else {
      const auto& o = scene == Scene::kPile ? objects[0] : objects[rng() % objects.size()];
      const float jitter = scene == Scene::kPile ? 0.6f : 0.3f;
      const float box[9] = {o[0] + jitter * (u(rng) - 0.5f), o[1] + jitter * (u(rng) - 0.5f), u(rng),
                            o[2] * (0.7f + 0.6f * u(rng)), o[3] * (0.7f + 0.6f * u(rng)), 1,
                            o[4] + 0.6f * (u(rng) - 0.5f), 0, 0};
      std::copy(box, box + 9, b);
    }
  }
  for (float& s : p.scores) s = 0.011f + 0.989f * u(rng);  // all above score_thr = 0.01
  return p;
}

void run(benchmark::State& state, Scene scene, bool hold_every_pair) {
  const Problem p = make_problem(scene, 42);
  NmsCapacity capacity = nms_worst_case_capacity(kCandidates, kClasses);
  if (!hold_every_pair) capacity.max_overlap_pairs = 250000;
  std::vector<std::byte> workspace(rotated_nms_workspace_bytes(capacity));
  const size_t out_capacity = size_t(kCandidates) * kClasses;
  std::vector<float> boxes(out_capacity * 9), scores(out_capacity);
  std::vector<uint32_t> labels(out_capacity);
  NmsSummary summary;
  for (auto _ : state) {
    auto r = rotated_nms({p.boxes, p.scores, kClasses}, {}, {capacity, workspace}, {boxes, labels, scores, {}});
    if (!r) {
      state.SkipWithError(r.status().message());
      return;
    }
    summary = *r;
    benchmark::DoNotOptimize(boxes.data());
  }
  state.counters["kept"] = summary.boxes;
  state.counters["pairs"] = double(summary.overlap_pairs);
  state.counters["ious"] = double(summary.iou_evaluations);
  state.counters["fallback"] = summary.pair_capacity_exceeded;
  state.counters["workspace_MB"] = double(workspace.size()) / 1e6;
}

BENCHMARK_CAPTURE(run, clustered, Scene::kClustered, false)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(run, uniform, Scene::kUniform, false)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(run, pile_250k_pairs, Scene::kPile, false)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(run, pile_every_pair, Scene::kPile, true)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
