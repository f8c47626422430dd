#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "mink_cpu.h"
#include "embodied/nets/mink_resnet.h"
#include "embodied/ops/voxel_hash.h"
#include "support/parity.h"
#include "support/vk_fixture.h"

namespace ep::nets {
namespace {

class MinkResNetParity : public test::VkTest {};

// A room-like cloud (floor, two walls, a box) at 1 cm voxels through a reduced-width
// MinkResNet-34 on the device and in the CPU composition: identical coordinates per level and
// features within fp32 accumulation tolerance.
TEST_F(MinkResNetParity, LevelsMatchCpuComposition) {
  const uint32_t n_points = 6000, cap = 8192;
  std::mt19937 rng(42);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  std::vector<float> pts(n_points * 4, 0.f);
  for (uint32_t i = 0; i < n_points; ++i) {
    float x = u(rng) * 1.6f - 0.8f, y = u(rng) * 1.6f - 0.8f, z = u(rng) * 1.2f;
    switch (i % 4) {
      case 0: z = 0.f; break;                  // floor
      case 1: x = -0.8f; break;                // wall
      case 2: y = 0.8f; break;                 // wall
      default: x = 0.2f + 0.3f * u(rng); y = -0.2f; z = 0.4f * u(rng); break;  // box face
    }
    pts[i * 4] = x; pts[i * 4 + 1] = y; pts[i * 4 + 2] = z;
  }
  MinkResNetSpec spec;
  spec.stem_channels = 8;
  spec.channels = {8, 16, 16, 24};
  spec.blocks = {1, 2, 1, 1};
  spec.capacity = cap;
  MapTensorSource src;
  test::add_random_mink_resnet(src, spec, 3);
  auto inferred = infer_mink_resnet_spec(src);
  ASSERT_TRUE(inferred.has_value()) << inferred.status().message();
  EXPECT_EQ(inferred->channels, spec.channels);
  EXPECT_EQ(inferred->blocks, spec.blocks);

  ops::VoxelizeParams vp;
  vp.point_capacity = n_points;
  vp.row_capacity = cap;
  ops::VoxelSetReference l0;
  ops::voxelize_reference(vp, pts.data(), n_points, &l0);
  test::CpuSparse input;
  input.coords = l0.coords;
  input.channels = 3;
  for (const auto& f : l0.feats) input.feats.insert(input.feats.end(), f.begin(), f.end());
  const auto want = test::mink_resnet_cpu(src, spec, input);

  vk::GraphBuilder g(test::device(), test::kernels());
  WeightStore store;
  CountSlots slots;
  const uint32_t c_points = slots.take(), c_new = slots.take(), c_base = slots.take(), c_over = slots.take();
  SparseTensor in;
  in.channels = 3;
  in.capacity = cap;
  in.stride = 1;
  in.count_index = slots.take();
  in.coords = g.tensor("l0 coords", cap * 16, vk::MemoryCategory::kState);
  in.feats = g.tensor("l0 feats", cap * 16, vk::MemoryCategory::kState);
  in.table = make_voxel_table(g, "l0", ops::voxel_table_slots(cap, n_points), vk::MemoryCategory::kState);
  auto net = MinkResNet::load(g, store, src, spec, slots);
  ASSERT_TRUE(net.has_value()) << net.status().message();
  std::vector<uint32_t> counts(slots.size(), 0);
  counts[c_points] = n_points;
  auto tcounts = g.tensor("counts", counts.size() * 4, vk::MemoryCategory::kState, counts.data());
  auto tpts = g.tensor("points", pts.size() * 4, vk::MemoryCategory::kState, pts.data());
  SetScratch scratch = make_set_scratch(g, cap);
  ops::record_voxel_table_clear(g, in.table);
  ASSERT_TRUE(ops::record_voxelize(g, vp, tpts, in.table, scratch.voxel, in.coords, in.feats, tcounts,
                                   {c_points, in.count_index, c_new, c_base, c_over}).is_ok());
  ASSERT_TRUE(net->record(g, in, tcounts).is_ok());
  // Copy the outputs out of the activation arena into state tensors the test can read.
  std::array<vk::TensorId, 4> out_coords, out_feats;
  for (int l = 0; l < 4; ++l) {
    const SparseTensor& o = net->outputs()[l];
    out_coords[l] = g.tensor("out coords", o.capacity * 16, vk::MemoryCategory::kState);
    out_feats[l] = g.tensor("out feats", ops::sparse_feature_bytes(o.capacity, o.channels), vk::MemoryCategory::kState);
    g.copy(o.coords.tensor, o.coords.offset, out_coords[l], 0, o.capacity * 16);
    g.copy(o.feats.tensor, o.feats.offset, out_feats[l], 0, ops::sparse_feature_bytes(o.capacity, o.channels));
  }
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  store.release();
  ASSERT_TRUE((*graph)->run(0).is_ok());
  std::vector<uint32_t> got_counts(counts.size());
  ASSERT_TRUE((*graph)->download(tcounts, got_counts.data(), got_counts.size() * 4).is_ok());
  if (got_counts[in.count_index] != l0.coords.size()) {
    std::vector<int32_t> c0(size_t(got_counts[in.count_index]) * 4);
    ASSERT_TRUE((*graph)->download(in.coords.tensor, c0.data(), c0.size() * 4).is_ok());
    for (size_t r = 0; r < c0.size() / 4; ++r) {
      if (r >= l0.coords.size() || c0[r * 4] != l0.coords[r][0] || c0[r * 4 + 1] != l0.coords[r][1] || c0[r * 4 + 2] != l0.coords[r][2]) {
        ADD_FAILURE() << "row " << r << " device " << c0[r * 4] << "," << c0[r * 4 + 1] << "," << c0[r * 4 + 2];
        break;
      }
    }
  }
  ASSERT_EQ(got_counts[in.count_index], l0.coords.size());

  for (int l = 0; l < 4; ++l) {
    const SparseTensor& o = net->outputs()[l];
    const test::CpuSparse& w = want[l];
    const uint32_t rows = got_counts[o.count_index];
    ASSERT_EQ(rows, w.coords.size()) << "level " << l;
    EXPECT_EQ(o.stride, w.stride);
    std::vector<int32_t> coords(size_t(rows) * 4);
    ASSERT_TRUE((*graph)->download(out_coords[l], coords.data(), coords.size() * 4).is_ok());
    for (uint32_t r = 0; r < rows; ++r)
      for (int a = 0; a < 3; ++a) ASSERT_EQ(coords[r * 4 + a], w.coords[r][a]) << "level " << l << " row " << r;
    const uint32_t c4 = (o.channels + 3) / 4;
    std::vector<float> f4(size_t(rows) * c4 * 4), f(size_t(rows) * o.channels);
    ASSERT_TRUE((*graph)->download(out_feats[l], f4.data(), f4.size() * 4).is_ok());
    for (uint32_t r = 0; r < rows; ++r)
      for (uint32_t c = 0; c < o.channels; ++c) f[size_t(r) * o.channels + c] = f4[size_t(r) * c4 * 4 + c];
    EXPECT_PARITY(f, w.feats, 1e-10, 1e-3) << "level " << l;
  }
}

}  // namespace
}  // namespace ep::nets
