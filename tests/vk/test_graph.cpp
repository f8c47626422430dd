#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "embodied/ops/elementwise.h"
#include "support/vk_fixture.h"

namespace ep::vk {
namespace {

using test::device;
using test::kernels;

class GraphTest : public test::VkTest {};

ops::ElementwiseParams add(uint32_t n) { return {ops::ElementwiseOp::kAdd, ops::Activation::kNone, n, 0}; }

TEST_F(GraphTest, BarriersOnlyWhereCommandsDepend) {
  GraphBuilder g(device(), kernels());
  const uint32_t n = 1024;
  std::vector<float> ones(n, 1.f);
  TensorId a = g.tensor("a", n * 4, MemoryCategory::kState, ones.data());
  TensorId b = g.tensor("b", n * 4, MemoryCategory::kState, ones.data());
  TensorId c = g.tensor("c", n * 4, MemoryCategory::kState);
  TensorId d = g.tensor("d", n * 4, MemoryCategory::kState);
  TensorId e = g.tensor("e", n * 4, MemoryCategory::kState);
  // c = a + b and d = a + a are independent: no barrier between them.
  ASSERT_TRUE(ops::record_elementwise(g, add(n), a, b, c).is_ok());
  ASSERT_TRUE(ops::record_elementwise(g, add(n), a, a, d).is_ok());
  // e = c + d reads both: one barrier.
  ASSERT_TRUE(ops::record_elementwise(g, add(n), c, d, e).is_ok());
  // a = e + e writes what the first two read (WAR) and reads e (RAW): one more barrier.
  ASSERT_TRUE(ops::record_elementwise(g, add(n), e, e, a).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  EXPECT_EQ((*graph)->barriers_in_segment(0), 2u);
  ASSERT_TRUE((*graph)->run(0).is_ok());
  std::vector<float> out(n);
  ASSERT_TRUE((*graph)->download(a, out.data(), n * 4).is_ok());
  for (float v : out) ASSERT_EQ(v, 8.f);  // e = 2 + 2, a = e + e
}

TEST_F(GraphTest, PlansActivationsAndPinsTheFootprint) {
  GraphBuilder g(device(), kernels());
  const uint32_t n = 4096;  // 16 KiB per tensor
  std::vector<float> x(n, 0.5f);
  TensorId w = g.tensor("w", n * 4, MemoryCategory::kWeights, x.data());
  TensorId in = g.tensor("in", n * 4, MemoryCategory::kStaging);
  TensorId t[4];
  for (int i = 0; i < 4; ++i) t[i] = g.tensor("t", n * 4, MemoryCategory::kActivations);
  TensorId outp = g.tensor("out", n * 4, MemoryCategory::kStaging);
  g.begin_stage("chain");
  g.copy(in, 0, t[0], 0, n * 4);
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(ops::record_elementwise(g, add(n), t[i], w, t[i + 1]).is_ok());
  g.copy(t[3], 0, outp, 0, n * 4);
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  const Footprint& f = (*graph)->footprint();
  // Pinned plan: a chain of four 16 KiB activations needs two slots.
  EXPECT_EQ(f.bytes[int(MemoryCategory::kActivations)], 2u * 16384);
  EXPECT_EQ(f.activations_unplanned_bytes, 4u * 16384);
  EXPECT_EQ(f.bytes[int(MemoryCategory::kWeights)], 16384u);
  EXPECT_EQ(f.bytes[int(MemoryCategory::kStaging)], 2u * 16384 + 65536);  // + upload window
  EXPECT_EQ(f.blocks[int(MemoryCategory::kActivations)], 1u);
  EXPECT_EQ(f.dispatches, 3u);
  std::vector<float> ones(n, 1.f);
  ASSERT_TRUE((*graph)->write(in, ones.data(), n * 4).is_ok());
  ASSERT_TRUE((*graph)->run(0).is_ok());
  std::vector<float> res(n);
  ASSERT_TRUE((*graph)->read(outp, res.data(), n * 4).is_ok());
  for (float v : res) ASSERT_FLOAT_EQ(v, 2.5f);
  ASSERT_EQ((*graph)->timings().size(), 1u);
  if (device().limits().timestamps) { EXPECT_GT((*graph)->timings()[0].gpu_ms, 0.0); }
}

TEST_F(GraphTest, RefusesBindingsLargerThanTheDeviceAllows) {
  test::SmallBindingDevice small(1 << 16);  // pretend a 64 KiB maxStorageBufferRange
  ASSERT_TRUE(small.ok()) << small.error;
  GraphBuilder g(*small.ctx, *small.kernels);
  const uint32_t n = 1 << 15;  // 128 KiB
  TensorId a = g.tensor("big", n * 4, MemoryCategory::kState);
  ASSERT_TRUE(ops::record_elementwise(g, add(n), a, a, a).is_ok());
  auto graph = g.build();
  ASSERT_FALSE(graph.has_value());
  EXPECT_EQ(graph.status().code(), StatusCode::kUnsupported);
  EXPECT_NE(std::string(graph.status().message()).find("maxStorageBufferRange"), std::string::npos);
}

TEST_F(GraphTest, NoCreationAfterSeal) {
  ContextOptions o = options_from_environment();
  auto ctx = Context::create(o);
  ASSERT_TRUE(ctx.has_value());
  auto kc = KernelCache::create(**ctx);
  ASSERT_TRUE(kc.has_value());
  (*ctx)->seal();
  GraphBuilder g(**ctx, **kc);
  TensorId a = g.tensor("a", 1024, MemoryCategory::kState);
  g.fill(a, 0, 1024, 0);
  auto graph = g.build();
  ASSERT_FALSE(graph.has_value());
  EXPECT_EQ(graph.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_GT((*ctx)->creation_counts().refused, 0u);
  (*ctx)->unseal_for_teardown();
}

TEST_F(GraphTest, RejectsOutOfRangeArgumentsAtRecordTime) {
  GraphBuilder g(device(), kernels());
  TensorId a = g.tensor("a", 64, MemoryCategory::kState);
  Status s = ops::record_elementwise(g, add(32), a, a, a);  // 128 bytes of a 64-byte tensor
  EXPECT_EQ(s.code(), StatusCode::kOutOfRange);
  g.copy(a, 0, a, 32, 64);
  EXPECT_EQ(g.status().code(), StatusCode::kOutOfRange);
}

TEST_F(GraphTest, UnknownShaderIsNotFound) {
  GraphBuilder g(device(), kernels());
  TensorId a = g.tensor("a", 64, MemoryCategory::kState);
  Arg args[] = {in(a, 64)};
  EXPECT_EQ(g.dispatch("no_such_shader", {}, args, nullptr, 0, {}).code(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace ep::vk

namespace ep::vk {
namespace {

TEST_F(GraphTest, TensorsLargerThanOneAllocationAreReportedNotCrashed) {
  ContextOptions o = options_from_environment();
  o.max_allocation_bytes_override = 1 << 20;  // pretend the device allows 1 MiB per allocation
  auto small = Context::create(o);
  ASSERT_TRUE(small.has_value());
  auto kc = KernelCache::create(**small);
  ASSERT_TRUE(kc.has_value());
  GraphBuilder g(**small, **kc);
  g.tensor("huge weights", 2 << 20, MemoryCategory::kWeights);
  auto graph = g.build();
  ASSERT_FALSE(graph.has_value());
  EXPECT_EQ(graph.status().code(), StatusCode::kOutOfMemory);
  EXPECT_NE(std::string(graph.status().message()).find("huge weights"), std::string::npos);
}

// A graph of two elementwise dispatches in stage "sum", run twice, and its profile report.
ProfileReport profile_of_two_adds(bool profile_dispatches, bool* timestamps) {
  ContextOptions o = options_from_environment();
  o.profile_dispatches = profile_dispatches;
  auto ctx = Context::create(o);
  EXPECT_TRUE(ctx.has_value());
  if (!ctx.has_value()) return {};
  *timestamps = (*ctx)->limits().timestamps;
  auto kc = KernelCache::create(**ctx);
  EXPECT_TRUE(kc.has_value());
  if (!kc.has_value()) return {};
  GraphBuilder g(**ctx, **kc);
  TensorId a = g.tensor("a", 256, MemoryCategory::kState);
  TensorId b = g.tensor("b", 256, MemoryCategory::kState);
  ops::ElementwiseParams p{ops::ElementwiseOp::kAdd, ops::Activation::kNone, 64, 0};
  g.begin_stage("sum");
  EXPECT_TRUE(ops::record_elementwise(g, p, a, a, b).is_ok());
  EXPECT_TRUE(ops::record_elementwise(g, p, b, b, a).is_ok());
  auto graph = g.build();
  EXPECT_TRUE(graph.has_value()) << graph.status().message();
  if (!graph.has_value()) return {};
  EXPECT_TRUE((*graph)->run(0).is_ok());
  EXPECT_TRUE((*graph)->run(0).is_ok());
  return (*graph)->profile_report();
}

TEST_F(GraphTest, ProfileReportListsTheKernelsOnlyWhenProfiling) {
  bool timestamps = false;
  const ProfileReport off = profile_of_two_adds(false, &timestamps);
  EXPECT_TRUE(off.empty());
  EXPECT_EQ(off.runs, 0u);
  const ProfileReport on = profile_of_two_adds(true, &timestamps);
  if (!timestamps) GTEST_SKIP() << "the device has no timestamps";
  ASSERT_FALSE(on.empty());
  EXPECT_EQ(on.runs, 2u);
  double share = 0;
  size_t kernels = 0;
  for (const ProfileReport::Entry& e : on.entries) {
    EXPECT_TRUE(e.name == "sum" || e.name.rfind("sum/", 0) == 0) << e.name;  // the stage, then "<stage>/<kernel>"
    if (e.name.rfind("sum/", 0) == 0) ++kernels;
    EXPECT_GE(e.ms_per_run, 0.0);
    share += e.share;
  }
  EXPECT_GE(kernels, 1u);
  if (on.ms_per_run > 0) {
    EXPECT_NEAR(share, 1.0, 1e-9);
  }
  char* text = nullptr;
  size_t size = 0;
  std::FILE* out = open_memstream(&text, &size);
  ASSERT_NE(out, nullptr);
  write_profile_report(off, out);
  std::fflush(out);
  EXPECT_EQ(size, 0u);
  write_profile_report(on, out);
  std::fclose(out);
  EXPECT_NE(std::string(text, size).find("sum/"), std::string::npos);
  std::free(text);
}

TEST_F(GraphTest, WeightsSpreadOverSeveralAllocationsWhenNeeded) {
  ContextOptions o = options_from_environment();
  o.max_allocation_bytes_override = 1 << 20;
  auto small = Context::create(o);
  ASSERT_TRUE(small.has_value());
  auto kc = KernelCache::create(**small);
  ASSERT_TRUE(kc.has_value());
  GraphBuilder g(**small, **kc);
  std::vector<float> data(192 * 1024, 2.f);  // 768 KiB each: two cannot share a 1 MiB block
  TensorId a = g.tensor("a", data.size() * 4, MemoryCategory::kWeights, data.data());
  TensorId b = g.tensor("b", data.size() * 4, MemoryCategory::kWeights, data.data());
  TensorId c = g.tensor("c", data.size() * 4, MemoryCategory::kState);
  ops::ElementwiseParams p{ops::ElementwiseOp::kAdd, ops::Activation::kNone, uint32_t(data.size()), 0};
  ASSERT_TRUE(ops::record_elementwise(g, p, a, b, c).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  EXPECT_EQ((*graph)->footprint().blocks[int(MemoryCategory::kWeights)], 2u);
  ASSERT_TRUE((*graph)->run(0).is_ok());
  std::vector<float> out(data.size());
  ASSERT_TRUE((*graph)->download(c, out.data(), out.size() * 4).is_ok());
  EXPECT_EQ(out.front(), 4.f);
  EXPECT_EQ(out.back(), 4.f);
}

TEST_F(GraphTest, PipelineCacheRoundTripsThroughAFile) {
  const std::string path = ::testing::TempDir() + "ep_pipeline_cache.bin";
  std::remove(path.c_str());
  {
    auto kc = KernelCache::create(device(), path);
    ASSERT_TRUE(kc.has_value());
    ASSERT_TRUE((*kc)->get("elementwise", {1, 0}).has_value());
    ASSERT_TRUE((*kc)->save().is_ok());
  }
  FILE* f = std::fopen(path.c_str(), "rb");
  ASSERT_NE(f, nullptr);
  std::fseek(f, 0, SEEK_END);
  EXPECT_GT(std::ftell(f), 0);
  std::fclose(f);
  auto again = KernelCache::create(device(), path);  // seeded from the file
  ASSERT_TRUE(again.has_value());
  EXPECT_TRUE((*again)->get("elementwise", {1, 0}).has_value());
  std::remove(path.c_str());
}

TEST_F(GraphTest, KernelInterfaceMismatchIsRefused) {
  GraphBuilder g(device(), kernels());
  TensorId a = g.tensor("a", 64, MemoryCategory::kState);
  const Arg two[] = {in(a, 64), out(a, 64)};
  const uint32_t push[2] = {16, 0};
  Status s = g.dispatch("elementwise", {}, two, push, sizeof(push), {});
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(s.message()).find("bindings"), std::string::npos);
  const Arg three[] = {in(a, 64), in(a, 64), out(a, 64)};
  s = g.dispatch("elementwise", {}, three, push, 4, {});
  EXPECT_NE(std::string(s.message()).find("push-constant"), std::string::npos);
}

}  // namespace
}  // namespace ep::vk
