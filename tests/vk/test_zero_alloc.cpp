// The fixed-memory promise of the engine: after start-up, running a recorded graph round after
// round makes no heap allocation on project threads and creates no Vulkan object or memory.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <vector>

#include "embodied/core/alloc_stats.h"
#include "embodied/core/host_arena.h"
#include "embodied/core/process_memory.h"
#include "embodied/ops/conv2d.h"
#include "embodied/ops/elementwise.h"
#include "support/vk_fixture.h"

namespace ep {
namespace {

TEST(ZeroAllocation, ManyRoundsAfterStartUpAllocateNothing) {
  ASSERT_TRUE(alloc::hooks_installed()) << "this binary must link the allocation interposers";
  alloc::register_project_thread();
  auto ctx = vk::Context::create(vk::options_from_environment());
  ASSERT_TRUE(ctx.has_value()) << ctx.status().message();
  auto kernels = vk::KernelCache::create(**ctx);
  ASSERT_TRUE(kernels.has_value());

  // A small two-op graph: conv 3x3 + ReLU, then add a bias vector, staged in and out.
  ops::Conv2dShape s;
  s.cin = 8; s.height = 20; s.width = 24; s.cout = 16; s.kernel_h = s.kernel_w = 3; s.pad_h = s.pad_w = 1;
  const ops::Conv2dOptions opt{ops::Activation::kRelu, false, {}};
  std::vector<float> w(size_t(s.cout) * s.cin * 9, 0.05f), b(s.cout, 0.1f);
  std::vector<float> pw(ops::conv2d_packed_weight_floats(s, opt)), pb(ops::conv2d_packed_bias_floats(s, opt));
  ASSERT_TRUE(ops::pack_conv2d_weights(s, opt, w.data(), b.data(), pw, pb).is_ok());
  const uint64_t in_bytes = ops::conv2d_input_bytes(s), out_bytes = ops::conv2d_output_bytes(s);
  std::vector<float> ones(out_bytes / 4, 1.f);

  vk::GraphBuilder g(**ctx, **kernels);
  auto input = g.tensor("input", in_bytes, vk::MemoryCategory::kStaging);
  auto x = g.tensor("x", in_bytes, vk::MemoryCategory::kActivations);
  auto y = g.tensor("y", out_bytes, vk::MemoryCategory::kActivations);
  auto z = g.tensor("z", out_bytes, vk::MemoryCategory::kActivations);
  auto wt = g.tensor("w", pw.size() * 4, vk::MemoryCategory::kWeights, pw.data());
  auto bt = g.tensor("b", pb.size() * 4, vk::MemoryCategory::kWeights, pb.data());
  auto one = g.tensor("one", out_bytes, vk::MemoryCategory::kWeights, ones.data());
  auto output = g.tensor("output", out_bytes, vk::MemoryCategory::kStaging);
  g.begin_stage("conv");
  g.copy(input, 0, x, 0, in_bytes);
  ASSERT_TRUE(ops::record_conv2d(g, s, opt, x, wt, bt, {}, y).is_ok());
  g.begin_stage("add");
  ASSERT_TRUE(ops::record_elementwise(g, {ops::ElementwiseOp::kAdd, ops::Activation::kNone, uint32_t(out_bytes / 4), 0},
                                      y, one, z).is_ok());
  g.copy(z, 0, output, 0, out_bytes);
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();

  auto arena = HostArena::create(in_bytes + out_bytes);
  ASSERT_TRUE(arena.has_value());
  auto host_in = arena->allocate_array<float>(in_bytes / 4, "input frame");
  auto host_out = arena->allocate_array<float>(out_bytes / 4, "output");
  ASSERT_TRUE(host_in.has_value() && host_out.has_value());

  // End of start-up.
  (*ctx)->seal();
  arena->seal();
  const alloc::Counts before = alloc::snapshot();
  const vk::CreationCounts created_before = (*ctx)->creation_counts();

  constexpr int kRounds = 200;
  int failures = 0;
  for (int round = 0; round < kRounds; ++round) {
    for (size_t i = 0; i < host_in->size(); ++i) (*host_in)[i] = float((i + round) % 7) * 0.1f;
    failures += !(*graph)->write(input, host_in->data(), in_bytes).is_ok();
    failures += !(*graph)->run(0).is_ok();
    failures += !(*graph)->read(output, host_out->data(), out_bytes).is_ok();
  }
  // What the loops call after their first frame: the shader compiler's code pages leave the
  // resident set (lavapipe's libLLVM: every pipeline is compiled by now), allocating nothing,
  // and the graph runs on.
  const uint64_t compiler_released = release_compiler_code();
  for (int round = 0; round < 3; ++round) failures += !(*graph)->run(0).is_ok();
  const alloc::Counts used = alloc::difference(alloc::snapshot(), before);
  const vk::CreationCounts created_after = (*ctx)->creation_counts();
  (*ctx)->unseal_for_teardown();

  EXPECT_EQ(failures, 0);
  if ((*ctx)->device_name().find("llvmpipe") != std::string::npos) EXPECT_GT(compiler_released, 0u);
  EXPECT_EQ(used.project_new, 0u) << "operator new on a project thread after start-up";
  EXPECT_EQ(used.project_malloc, 0u) << "malloc on a project thread after start-up";
  EXPECT_EQ(created_after.objects, created_before.objects);
  EXPECT_EQ(created_after.allocations, created_before.allocations);
  EXPECT_EQ(created_after.refused, created_before.refused);
  std::printf("driver allocations per round: %.2f (reported, not asserted)\n", double(used.driver) / kRounds);
  // Sanity of the work itself: relu(conv) + 1 >= 1 everywhere.
  for (float v : *host_out) ASSERT_GE(v, 1.f);
}

void* volatile g_sink = nullptr;  // keeps the compiler from eliding new/delete pairs

TEST(ZeroAllocation, CountersSeeAnAllocation) {
  // The counters are live: a deliberate allocation on a project thread is counted.
  alloc::register_project_thread();
  const alloc::Counts before = alloc::snapshot();
  g_sink = new std::vector<int>(1000);
  const alloc::Counts after = alloc::snapshot();
  delete static_cast<std::vector<int>*>(g_sink);
  EXPECT_GE(alloc::difference(after, before).project(), 1u);
  const alloc::Counts in_driver_before = alloc::snapshot();
  {
    alloc::ScopeGuard driver(alloc::Scope::kDriver);
    g_sink = new int[100];
    delete[] static_cast<int*>(g_sink);
  }
  const alloc::Counts d = alloc::difference(alloc::snapshot(), in_driver_before);
  EXPECT_EQ(d.project(), 0u);
  EXPECT_GE(d.driver, 1u);
}

}  // namespace
}  // namespace ep
