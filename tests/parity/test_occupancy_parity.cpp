// Parity of the occupancy network's parts on the device with the PyTorch reference
// (tools/reference/occupancy.py) on real redkitchen views, with a seeded tiny random checkpoint
// converted to a model file: ResNet-50 + FPN P2 per view, the grid image volume, the sparse
// branch and its densified level, the 3D neck level by level, the logits and >= 99.9 % of the
// labels. The fixture (make_occupancy_fixture.py) writes the reference's dumps.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "embodied/model/model_file.h"
#include "embodied/nets/imvoxel_neck.h"
#include "embodied/nets/mink_resnet.h"
#include "embodied/nets/resnet.h"
#include "model_fixture.h"
#include "npy_rows.h"
#include "embodied/ops/conv2d.h"
#include "embodied/ops/conv3d.h"
#include "embodied/ops/dense_grid.h"
#include "embodied/ops/view_fusion.h"
#include "embodied/perception/model_source.h"
#include "embodied/perception/occupancy_impl.h"
#include "support/parity.h"
#include "support/vk_fixture.h"

namespace ep {
namespace {

namespace fs = std::filesystem;
constexpr uint32_t X = 40, Y = 40, Z = 16, kCells = X * Y * Z;

class OccupancyParity : public test::ModelFixtureTest {
 protected:
  void SetUp() override { open_fixture("EP_PARITY_DIR", "tiny_occ.epm"); }
  std::vector<std::string> view_dirs() const {
    std::vector<std::string> v;
    for (const auto& e : fs::directory_iterator(dir_ + "/dump/views")) v.push_back(e.path().string());
    std::sort(v.begin(), v.end());
    return v;
  }
  // [C][cells] -> C4 volume and back.
  static std::vector<float> to_c4(const std::vector<float>& v, uint32_t c, uint64_t cells) {
    std::vector<float> out(ops::conv3d_volume_bytes(c, uint32_t(cells), 1, 1) / 4);
    ops::cxyz_to_c4(c, cells, v.data(), out.data());
    return out;
  }
  static std::vector<float> from_c4(vk::Graph& g, vk::TensorId t, uint32_t c, uint64_t cells, uint64_t offset = 0) {
    std::vector<float> v4(ops::conv3d_volume_bytes(c, uint32_t(cells), 1, 1) / 4), v(c * cells);
    EXPECT_TRUE(g.download(t, v4.data(), v4.size() * 4, offset).is_ok());
    ops::c4_to_cxyz(c, cells, v4.data(), v.data());
    return v;
  }
  // Relative max error against the tensor's scale (fp32 in another summation order).
  static double relative(const std::vector<float>& got, const std::vector<float>& want) {
    double m = 1e-6, e = 0;
    for (size_t i = 0; i < want.size(); ++i) m = std::max(m, double(std::fabs(want[i])));
    for (size_t i = 0; i < want.size(); ++i) e = std::max(e, double(std::fabs(got[i] - want[i])));
    return e / m;
  }
};

TEST_F(OccupancyParity, ModelLoadsAndCellCentresMatch) {
  EXPECT_EQ(model_->kind(), model::ModelKind::kOccupancy);
  EXPECT_EQ(model_->variant(), "tiny");
  EXPECT_EQ(model_->class_names().size(), 81u);
  EXPECT_EQ(model_->class_names()[0], "empty");
  auto rules = perception::read_occupancy_rules(model_->hyper());
  ASSERT_TRUE(rules.has_value()) << rules.status().message();
  EXPECT_EQ(rules->grid.shape, (std::array<uint32_t, 3>{X, Y, Z}));
  EXPECT_FLOAT_EQ(rules->grid.cell_size, 0.16f);
  EXPECT_FLOAT_EQ(rules->grid.origin[2], -0.78f);
  EXPECT_EQ(rules->voxel, 0.0025f);
  const std::vector<float> c4 = perception::occupancy_cell_centres(*rules);
  test::NpyF32 want = test::load_f32(dump("grid_centres"));
  ASSERT_EQ(want.data.size(), size_t(kCells) * 3);
  for (uint32_t i = 0; i < kCells; ++i)
    for (int a = 0; a < 3; ++a) ASSERT_EQ(c4[i * 4 + a], want.data[i * 3 + a]) << "cell " << i << " axis " << a;
}

// Per view: the normalised input through ResNet-50 and the FPN path to P2.
TEST_F(OccupancyParity, ImageEncoderAndFpnMatchReference) {
  auto spec = nets::infer_resnet_spec(*source_);
  ASSERT_TRUE(spec.has_value()) << spec.status().message();
  spec->height = spec->width = 480;
  for (const std::string& vdir : view_dirs()) {
    test::NpyF32 image = test::load_f32(vdir + "/image_input.npy");
    vk::GraphBuilder g(test::device(), test::kernels());
    nets::WeightStore store;
    auto net = nets::ResNet::load(g, store, *source_, *spec);
    ASSERT_TRUE(net.has_value()) << net.status().message();
    auto fpn = nets::FpnP2::load(g, store, *source_, net->output_shapes());
    ASSERT_TRUE(fpn.has_value()) << fpn.status().message();
    std::vector<float> in4(net->input_bytes() / 4);
    ops::nchw_to_c4(1, 3, 480, 480, image.data.data(), in4.data());
    auto tin = g.tensor("image", in4.size() * 4, vk::MemoryCategory::kState, in4.data());
    auto levels = net->record(g, tin);
    ASSERT_TRUE(levels.has_value());
    const nets::FeatureMap p2 = fpn->output_shape();
    auto out = g.tensor("p2", p2.bytes(), vk::MemoryCategory::kState);
    ASSERT_TRUE(fpn->record(g, *levels, out).has_value());
    auto graph = g.build();
    ASSERT_TRUE(graph.has_value()) << graph.status().message();
    ASSERT_TRUE((*graph)->run(0).is_ok());
    test::NpyF32 want = test::load_f32(vdir + "/fpn_p2.npy");
    ASSERT_EQ(want.shape, (std::vector<uint64_t>{p2.channels, p2.height, p2.width}));
    std::vector<float> got4(p2.bytes() / 4), got(want.data.size());
    ASSERT_TRUE((*graph)->download(out, got4.data(), got4.size() * 4).is_ok());
    ops::c4_to_nchw(1, p2.channels, p2.height, p2.width, got4.data(), got.data());
    EXPECT_LT(relative(got, want.data), 2e-4) << vdir;
  }
}

// The reference's P2 maps at the cell centres, all views added: the image volume and counts.
TEST_F(OccupancyParity, GridImageVolumeMatchesReference) {
  auto rules = perception::read_occupancy_rules(model_->hyper());
  ASSERT_TRUE(rules.has_value());
  const std::vector<float> centres = perception::occupancy_cell_centres(*rules);
  const auto views = view_dirs();
  const uint32_t slots = static_cast<uint32_t>(views.size());
  std::vector<uint32_t> params(ops::view_params_bytes(slots) / 4, 0);
  ops::write_view_params_header(params, ops::kNoSlot, ops::kNoSlot);
  for (uint32_t s = 0; s < slots; ++s) {
    test::NpyF32 proj = test::load_f32(views[s] + "/projection.npy");
    test::NpyF32 scale = test::load_f32(views[s] + "/scale_factor.npy");
    ops::ViewSlotParams v;
    v.active = true;
    std::copy(proj.data.begin(), proj.data.end(), v.projection.begin());
    v.scale_x = scale.data[0];
    v.scale_y = scale.data[1];
    ops::write_view_params_slot(params, s, v);
  }
  ops::ViewFusionLevel fl;
  fl.capacity = kCells;
  fl.rows_count = 0;
  fl.old_rows_count = 1;
  fl.centres = true;
  std::vector<uint32_t> counts = {kCells, 0};
  vk::GraphBuilder g(test::device(), test::kernels());
  auto tc = g.tensor("counts", 8, vk::MemoryCategory::kState, counts.data());
  auto tce = g.tensor("centres", centres.size() * 4, vk::MemoryCategory::kState, centres.data());
  auto tpar = g.tensor("params", params.size() * 4, vk::MemoryCategory::kState, params.data());
  std::vector<std::vector<float>> maps(slots);
  std::vector<float> window;  // the window's maps, slot after slot
  for (uint32_t s = 0; s < slots; ++s) {
    test::NpyF32 m = test::load_f32(views[s] + "/fpn_p2.npy");
    fl.channels = uint32_t(m.shape[0]), fl.map_h = uint32_t(m.shape[1]), fl.map_w = uint32_t(m.shape[2]);
    maps[s].resize(fl.map_bytes() / 4);
    ops::nchw_to_c4(1, fl.channels, fl.map_h, fl.map_w, m.data.data(), maps[s].data());
    window.insert(window.end(), maps[s].begin(), maps[s].end());
  }
  auto twin = g.tensor("view window", window.size() * 4, vk::MemoryCategory::kState, window.data());
  auto sums = g.tensor("sums", uint64_t(kCells) * (fl.channels / 4) * 16, vk::MemoryCategory::kState);
  auto views_t = g.tensor("views", uint64_t(kCells) * 4, vk::MemoryCategory::kState);
  auto vol = g.tensor("volume", ops::conv3d_volume_bytes(fl.channels, X, Y, Z), vk::MemoryCategory::kState);
  ASSERT_TRUE(ops::record_view_fusion(g, fl, slots, tce, twin, sums, views_t, tpar, tc).is_ok());
  ASSERT_TRUE(ops::record_view_fusion_volume(g, fl, sums, views_t, vol, tc).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());
  std::vector<uint32_t> got_n(kCells);
  ASSERT_TRUE((*graph)->download(views_t, got_n.data(), kCells * 4).is_ok());
  std::vector<uint64_t> cshape;
  auto want_n = test::load_i32(dump("image_count"), &cshape);
  ASSERT_EQ(cshape, (std::vector<uint64_t>{X, Y, Z}));
  uint32_t seen = 0;
  for (uint32_t i = 0; i < kCells; ++i) {
    ASSERT_EQ(int32_t(got_n[i]), want_n[i]) << "cell " << i;
    seen += got_n[i] > 0;
  }
  EXPECT_GT(seen, 1000u);
  test::NpyF32 want = test::load_f32(dump("image_volume"));
  auto got = from_c4(**graph, vol, fl.channels, kCells);
  // The same samples summed in the same view order, one division: exact up to the last ulp.
  EXPECT_PARITY(got, want.data, 1e-12, 1e-5);
}

// The reference's 2.5 mm voxels through MinkResNet-34, level 3 densified into the grid.
TEST_F(OccupancyParity, SparseBranchMatchesReference) {
  std::vector<uint64_t> shape;
  auto coords = test::load_i32(dump("input_coords"), &shape);
  test::NpyF32 feats = test::load_f32(dump("input_feats"));
  const uint32_t n = static_cast<uint32_t>(shape[0]), cap = n + 64;
  auto spec = nets::infer_mink_resnet_spec(*source_);
  ASSERT_TRUE(spec.has_value()) << spec.status().message();
  spec->capacity = cap;
  spec->level_capacity = nets::level_capacities(cap, 0.0025f, 100.f);
  vk::GraphBuilder g(test::device(), test::kernels());
  nets::WeightStore store;
  nets::CountSlots slots;
  nets::SparseTensor in;
  in.channels = 3;
  in.capacity = cap;
  in.count_index = slots.take();
  const uint32_t overflow = slots.take();
  auto c4 = test::coords4(coords, n, cap);
  auto f4 = test::pad_rows(feats.data, n, 3, cap);
  in.coords = g.tensor("input coords", c4.size() * 4, vk::MemoryCategory::kState, c4.data());
  in.feats = g.tensor("input feats", f4.size() * 4, vk::MemoryCategory::kState, f4.data());
  in.table = nets::make_voxel_table(g, "input", ops::voxel_table_slots(cap, cap), vk::MemoryCategory::kState);
  auto net = nets::MinkResNet::load(g, store, *source_, *spec, slots);
  ASSERT_TRUE(net.has_value()) << net.status().message();
  std::vector<uint32_t> counts(slots.size(), 0);
  counts[in.count_index] = n;
  auto tc = g.tensor("counts", counts.size() * 4, vk::MemoryCategory::kState, counts.data());
  ASSERT_TRUE(ops::record_index_rows(g, in.coords, cap, in.table, tc, in.count_index, overflow).is_ok());
  ASSERT_TRUE(net->record(g, in, tc).is_ok());
  const nets::SparseTensor& v4 = net->outputs()[3];
  ops::DensifyParams dp;
  dp.channels = v4.channels, dp.capacity = v4.capacity, dp.rows_count = v4.count_index, dp.cell = 64;
  dp.x = X, dp.y = Y, dp.z = Z;
  auto vol = g.tensor("point volume", ops::conv3d_volume_bytes(v4.channels, X, Y, Z), vk::MemoryCategory::kState);
  ASSERT_TRUE(ops::record_densify(g, dp, v4.coords, v4.feats, vol, tc).is_ok());
  auto oc = g.tensor("level 3 coords", uint64_t(v4.capacity) * 16, vk::MemoryCategory::kState);
  g.copy(v4.coords.tensor, v4.coords.offset, oc, 0, uint64_t(v4.capacity) * 16);
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());
  std::vector<uint32_t> got_counts(counts.size());
  ASSERT_TRUE((*graph)->download(tc, got_counts.data(), got_counts.size() * 4).is_ok());
  std::vector<uint64_t> ws;
  auto want_c = test::load_i32(dump("sparse_level3_coords"), &ws);
  const uint32_t rows = got_counts[v4.count_index];
  ASSERT_EQ(rows, ws[0]);
  std::vector<int32_t> c(size_t(rows) * 4);
  ASSERT_TRUE((*graph)->download(oc, c.data(), c.size() * 4).is_ok());
  ASSERT_EQ(test::coords3(c, rows), want_c) << "level 3 coordinates";
  test::NpyF32 want = test::load_f32(dump("point_volume"));
  EXPECT_LT(relative(from_c4(**graph, vol, v4.channels, kCells), want.data), 2e-4);
}

// The reference's [image, points] volume through the 3D neck and the head.
TEST_F(OccupancyParity, NeckAndHeadMatchReference) {
  auto spec = nets::infer_imvoxel_neck_spec(*source_);
  ASSERT_TRUE(spec.has_value()) << spec.status().message();
  for (bool fp16 : {false, true}) {
    spec->fp16_weights = fp16;
    vk::GraphBuilder g(test::device(), test::kernels());
    nets::WeightStore store;
    auto neck = nets::ImVoxelNeck::load(g, store, *source_, *spec);
    ASSERT_TRUE(neck.has_value()) << neck.status().message();
    auto head = nets::OccupancyHead::load(g, store, *source_, spec->out_channels, X, Y, Z, fp16);
    ASSERT_TRUE(head.has_value()) << head.status().message();
    test::NpyF32 input = test::load_f32(dump("neck_input"));
    const uint32_t cin = spec->in_channels;
    ASSERT_EQ(input.shape, (std::vector<uint64_t>{cin, X, Y, Z}));
    auto in4 = to_c4(input.data, cin, kCells);
    auto tin = g.tensor("input", in4.size() * 4, vk::MemoryCategory::kState, in4.data());
    nets::NeckTaps taps;
    std::array<vk::TensorId, 3> tx{}, ty{}, tup{};
    for (uint32_t i = 0; i < neck->levels(); ++i) {
      taps.x[i] = tx[i] = g.tensor("x", neck->level_bytes(i), vk::MemoryCategory::kState);
      if (i + 1 < neck->levels()) {
        taps.y[i] = ty[i] = g.tensor("y", neck->level_bytes(i), vk::MemoryCategory::kState);
        taps.up[i + 1] = tup[i + 1] = g.tensor("up", neck->level_bytes(i), vk::MemoryCategory::kState);
      }
    }
    auto out0 = g.tensor("out0", neck->output_bytes(), vk::MemoryCategory::kState);
    auto logits = g.tensor("logits", head->logits_bytes(), vk::MemoryCategory::kState);
    auto labels = g.tensor("labels", uint64_t(kCells) * 4, vk::MemoryCategory::kState);
    ASSERT_TRUE(neck->record(g, tin, out0, &taps).is_ok());
    ASSERT_TRUE(head->record(g, out0, logits, labels).is_ok());
    auto graph = g.build();
    ASSERT_TRUE(graph.has_value()) << graph.status().message();
    ASSERT_TRUE((*graph)->run(0).is_ok());
    // fp32: the reference's summation order differs; fp16 weights: the halves' rounding.
    const double tol = fp16 ? 2e-2 : 5e-4;
    for (uint32_t i = 0; i < neck->levels(); ++i) {
      const auto s = neck->level_size(i);
      const uint64_t cells = uint64_t(s[0]) * s[1] * s[2];
      const std::string I = std::to_string(i);
      EXPECT_LT(relative(from_c4(**graph, tx[i], neck->level_channels(i), cells), test::load_f32(dump("neck_x" + I)).data), tol)
          << "neck_x" << i << (fp16 ? " fp16" : "");
      if (i + 1 < neck->levels()) {
        EXPECT_LT(relative(from_c4(**graph, ty[i], neck->level_channels(i), cells), test::load_f32(dump("neck_y" + I)).data), tol)
            << "neck_y" << i;
        EXPECT_LT(relative(from_c4(**graph, tup[i + 1], neck->level_channels(i), cells),
                           test::load_f32(dump("neck_up" + std::to_string(i + 1))).data),
                  tol)
            << "neck_up" << i + 1;
      }
    }
    EXPECT_LT(relative(from_c4(**graph, out0, spec->out_channels, kCells), test::load_f32(dump("neck_out0")).data), tol);
    EXPECT_LT(relative(from_c4(**graph, logits, head->classes(), kCells), test::load_f32(dump("occ_logits")).data), tol);
    std::vector<uint32_t> got(kCells);
    ASSERT_TRUE((*graph)->download(labels, got.data(), kCells * 4).is_ok());
    auto want = test::load_i32(dump("occ_labels"));
    uint32_t same = 0;
    for (uint32_t i = 0; i < kCells; ++i) same += int32_t(got[i]) == want[i];
    const double agreement = double(same) / kCells;
    std::printf("%s weights: labels agree on %.3f %% of the cells\n", fp16 ? "fp16" : "fp32", agreement * 100);
    if (!fp16) {
      EXPECT_GE(agreement, 0.999);
    } else {
      EXPECT_GE(agreement, 0.95);  // halves move the logits by ~1e-3: near-ties flip
    }
  }
}

}  // namespace
}  // namespace ep
