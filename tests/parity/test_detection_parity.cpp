// Parity of the detection network on the device with the PyTorch reference (tools/reference),
// on real views of ../shared/data with a seeded tiny random checkpoint converted to a model
// file: per level, identical coordinates and features within tolerance, for the image encoder,
// the sparse encoder and the head. The fixture (make_detection_fixture.py) writes the
// reference's dumps; EP_PARITY_DIR points at them.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "embodied/model/model_file.h"
#include "embodied/nets/fcaf3d_head.h"
#include "embodied/nets/mink_resnet.h"
#include "embodied/nets/resnet.h"
#include "fused_levels.h"
#include "model_fixture.h"
#include "npy_rows.h"
#include "embodied/ops/conv2d.h"
#include "embodied/ops/view_fusion.h"
#include "embodied/perception/model_source.h"
#include "support/parity.h"
#include "support/vk_fixture.h"

namespace ep {
namespace {

namespace fs = std::filesystem;

class DetectionParity : public test::ModelFixtureTest {
 protected:
  void SetUp() override { open_fixture("EP_PARITY_DIR", "tiny.epm"); }
};

// Per view: the normalised 480x480 input through ResNet-50 (base width of the model).
TEST_F(DetectionParity, ImageEncoderMatchesReferencePerLevel) {
  auto spec = nets::infer_resnet_spec(*source_);
  ASSERT_TRUE(spec.has_value()) << spec.status().message();
  spec->height = spec->width = 480;
  int views = 0;
  for (const auto& entry : fs::directory_iterator(dir_ + "/dump/views")) {
    const std::string vdir = entry.path().string();
    test::NpyF32 image = test::load_f32(vdir + "/image_input.npy");
    ASSERT_EQ(image.shape, (std::vector<uint64_t>{3, 480, 480}));
    vk::GraphBuilder g(test::device(), test::kernels());
    nets::WeightStore store;
    auto net = nets::ResNet::load(g, store, *source_, *spec);
    ASSERT_TRUE(net.has_value()) << net.status().message();
    std::vector<float> in4(net->input_bytes() / 4);
    ops::nchw_to_c4(1, 3, 480, 480, image.data.data(), in4.data());
    auto tin = g.tensor("image", in4.size() * 4, vk::MemoryCategory::kState, in4.data());
    const auto shapes = net->output_shapes();
    std::array<vk::View, 4> outs;
    std::array<vk::TensorId, 4> ids;
    for (int l = 0; l < 4; ++l) ids[l] = g.tensor("level", shapes[l].bytes(), vk::MemoryCategory::kState), outs[l] = ids[l];
    ASSERT_TRUE(net->record(g, tin, outs).has_value());
    auto graph = g.build();
    ASSERT_TRUE(graph.has_value()) << graph.status().message();
    ASSERT_TRUE((*graph)->run(0).is_ok());
    for (int l = 0; l < 4; ++l) {
      test::NpyF32 want = test::load_f32(vdir + "/image_level" + std::to_string(l) + ".npy");
      ASSERT_EQ(want.shape, (std::vector<uint64_t>{shapes[l].channels, shapes[l].height, shapes[l].width}));
      std::vector<float> got4(shapes[l].bytes() / 4), got(want.data.size());
      ASSERT_TRUE((*graph)->download(ids[l], got4.data(), got4.size() * 4).is_ok());
      ops::c4_to_nchw(1, shapes[l].channels, shapes[l].height, shapes[l].width, got4.data(), got.data());
      // fp32 through ~50 convolutions in a different summation order: aim 1e-4 relative.
      EXPECT_PARITY(got, want.data, 1e-8, 1e-3) << vdir << " level " << l;
    }
    ++views;
  }
  EXPECT_GE(views, 1);
}

// The voxelized input through MinkResNet-34: identical coordinates per level, features close.
TEST_F(DetectionParity, SparseEncoderMatchesReferencePerLevel) {
  std::vector<uint64_t> shape;
  auto coords = test::load_i32(dump("input_coords"), &shape);
  test::NpyF32 feats = test::load_f32(dump("input_feats"));
  const uint32_t n = static_cast<uint32_t>(shape[0]), cap = n + 64;
  auto spec = nets::infer_mink_resnet_spec(*source_);
  ASSERT_TRUE(spec.has_value()) << spec.status().message();
  spec->capacity = cap;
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
  std::array<vk::TensorId, 4> oc, of;
  for (int l = 0; l < 4; ++l) {
    const nets::SparseTensor& o = net->outputs()[l];
    oc[l] = g.tensor("out coords", uint64_t(o.capacity) * 16, vk::MemoryCategory::kState);
    of[l] = g.tensor("out feats", ops::sparse_feature_bytes(o.capacity, o.channels), vk::MemoryCategory::kState);
    g.copy(o.coords.tensor, o.coords.offset, oc[l], 0, uint64_t(o.capacity) * 16);
    g.copy(o.feats.tensor, o.feats.offset, of[l], 0, ops::sparse_feature_bytes(o.capacity, o.channels));
  }
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());
  std::vector<uint32_t> got_counts(counts.size());
  ASSERT_TRUE((*graph)->download(tc, got_counts.data(), got_counts.size() * 4).is_ok());
  for (int l = 0; l < 4; ++l) {
    const nets::SparseTensor& o = net->outputs()[l];
    std::vector<uint64_t> ws;
    auto want_c = test::load_i32(dump("sparse_level" + std::to_string(l) + "_coords"), &ws);
    test::NpyF32 want_f = test::load_f32(dump("sparse_level" + std::to_string(l) + "_feats"));
    const uint32_t rows = got_counts[o.count_index];
    ASSERT_EQ(rows, ws[0]) << "level " << l;
    std::vector<int32_t> c(size_t(rows) * 4);
    ASSERT_TRUE((*graph)->download(oc[l], c.data(), c.size() * 4).is_ok());
    ASSERT_EQ(test::coords3(c, rows), want_c) << "level " << l << " coordinates";
    std::vector<float> f(ops::sparse_feature_bytes(rows, o.channels) / 4);
    ASSERT_TRUE((*graph)->download(of[l], f.data(), f.size() * 4).is_ok());
    EXPECT_PARITY(test::unpad_rows(f, rows, o.channels), want_f.data, 1e-8, 1e-3) << "level " << l;
  }
}

// Fusion of the reference's image levels at the reference's sparse rows, all views in the window
// (a batch, as the multi-view answer computes it): image part, valid counts and fused rows.
TEST_F(DetectionParity, FusionMatchesReferencePerLevel) {
  std::vector<std::string> view_dirs;
  for (const auto& e : fs::directory_iterator(dir_ + "/dump/views")) view_dirs.push_back(e.path().string());
  std::sort(view_dirs.begin(), view_dirs.end());
  const uint32_t slots = static_cast<uint32_t>(view_dirs.size());
  std::vector<uint32_t> params(ops::view_params_bytes(slots) / 4, 0);
  ops::write_view_params_header(params, ops::kNoSlot, ops::kNoSlot);
  for (uint32_t s = 0; s < slots; ++s) {
    test::NpyF32 proj = test::load_f32(view_dirs[s] + "/projection.npy");
    test::NpyF32 scale = test::load_f32(view_dirs[s] + "/scale_factor.npy");
    ops::ViewSlotParams v;
    v.active = true;
    std::copy(proj.data.begin(), proj.data.end(), v.projection.begin());
    v.scale_x = scale.data[0];
    v.scale_y = scale.data[1];
    ops::write_view_params_slot(params, s, v);
  }
  for (int l = 0; l < 4; ++l) {
    const std::string L = std::to_string(l);
    std::vector<uint64_t> cs;
    auto coords = test::load_i32(dump("sparse_level" + L + "_coords"), &cs);
    test::NpyF32 sparse = test::load_f32(dump("sparse_level" + L + "_feats"));
    const uint32_t rows = static_cast<uint32_t>(cs[0]), cap = rows + 16, cs_ch = static_cast<uint32_t>(sparse.shape[1]);
    vk::GraphBuilder g(test::device(), test::kernels());
    std::vector<std::vector<float>> maps(slots);
    ops::ViewFusionLevel fl;
    fl.capacity = cap;
    fl.rows_count = 0;
    fl.old_rows_count = 1;
    std::vector<uint32_t> counts = {rows, 0};
    auto tc = g.tensor("counts", 8, vk::MemoryCategory::kState, counts.data());
    auto c4 = test::coords4(coords, rows, cap);
    auto tco = g.tensor("coords", c4.size() * 4, vk::MemoryCategory::kState, c4.data());
    auto sp4 = test::pad_rows(sparse.data, rows, cs_ch, cap);
    auto tsp = g.tensor("sparse", sp4.size() * 4, vk::MemoryCategory::kState, sp4.data());
    auto tpar = g.tensor("params", params.size() * 4, vk::MemoryCategory::kState, params.data());
    std::vector<float> window;  // the window's maps, slot after slot
    for (uint32_t s = 0; s < slots; ++s) {
      test::NpyF32 m = test::load_f32(view_dirs[s] + "/image_level" + L + ".npy");
      fl.channels = static_cast<uint32_t>(m.shape[0]);
      fl.map_h = static_cast<uint32_t>(m.shape[1]);
      fl.map_w = static_cast<uint32_t>(m.shape[2]);
      maps[s].resize(fl.map_bytes() / 4);
      ops::nchw_to_c4(1, fl.channels, fl.map_h, fl.map_w, m.data.data(), maps[s].data());
      window.insert(window.end(), maps[s].begin(), maps[s].end());
    }
    auto twin = g.tensor("view window", window.size() * 4, vk::MemoryCategory::kState, window.data());
    auto sums = g.tensor("sums", uint64_t(cap) * ((fl.channels + 3) / 4) * 16, vk::MemoryCategory::kState);
    auto views = g.tensor("views", uint64_t(cap) * 4, vk::MemoryCategory::kState);
    auto fused = g.tensor("fused", uint64_t(cap) * ((cs_ch + fl.channels + 3) / 4) * 16, vk::MemoryCategory::kState);
    ASSERT_TRUE(ops::record_view_fusion(g, fl, slots, tco, twin, sums, views, tpar, tc).is_ok());
    ASSERT_TRUE(ops::record_view_fusion_concat(g, fl, cs_ch, tsp, sums, views, fused, tc).is_ok());
    auto graph = g.build();
    ASSERT_TRUE(graph.has_value()) << graph.status().message();
    ASSERT_TRUE((*graph)->run(0).is_ok());
    std::vector<uint32_t> got_views(rows);
    ASSERT_TRUE((*graph)->download(views, got_views.data(), rows * 4).is_ok());
    auto want_count = test::load_i32(dump("image_level" + L + "_count"));
    size_t count_diff = 0;
    for (uint32_t r = 0; r < rows; ++r) count_diff += got_views[r] != uint32_t(want_count[r]);
    EXPECT_EQ(count_diff, 0u) << "level " << l << " valid-view counts";
    const uint32_t fch = cs_ch + fl.channels;
    std::vector<float> f4(uint64_t(rows) * ((fch + 3) / 4) * 4);
    ASSERT_TRUE((*graph)->download(fused, f4.data(), f4.size() * 4).is_ok());
    test::NpyF32 want = test::load_f32(dump("fused_level" + L + "_feats"));
    EXPECT_PARITY(test::unpad_rows(f4, rows, fch), want.data, 1e-10, 1e-4) << "level " << l << " fused rows";
  }
}

// The head on the reference's fused levels: per level the same rows (union, prune, kept) and
// the same predictions, within tolerance.
TEST_F(DetectionParity, HeadMatchesReferencePerLevel) {
  auto spec = nets::infer_head_spec(*source_);
  ASSERT_TRUE(spec.has_value()) << spec.status().message();
  auto budget = model_->get_int("mode.multiview.pts_prune_threshold");
  ASSERT_TRUE(budget.has_value());
  spec->prune_budget = static_cast<uint32_t>(*budget);
  vk::GraphBuilder g(test::device(), test::kernels());
  nets::WeightStore store;
  nets::CountSlots slots;
  const uint32_t overflow = slots.take();
  test::FusedLevels fused;
  test::load_fused_levels(dir_ + "/dump", g, slots, &fused);
  std::array<nets::SparseTensor, 4>& levels = fused.levels;
  const std::array<uint32_t, 4>& rows = fused.rows;
  auto head = nets::Fcaf3dHead::load(g, store, *source_, *spec, levels, slots, true);
  ASSERT_TRUE(head.has_value()) << head.status().message();
  std::vector<uint32_t> counts(slots.size(), 0);
  for (int l = 0; l < 4; ++l) counts[levels[l].count_index] = rows[l];
  auto tc = g.tensor("counts", counts.size() * 4, vk::MemoryCategory::kState, counts.data());
  for (int l = 0; l < 4; ++l) {
    ASSERT_TRUE(ops::record_index_rows(g, levels[l].coords, levels[l].capacity, levels[l].table, tc, levels[l].count_index,
                                       overflow).is_ok());
  }
  ASSERT_TRUE(head->record(g, levels, tc).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());
  std::vector<uint32_t> gc(counts.size());
  ASSERT_TRUE((*graph)->download(tc, gc.data(), gc.size() * 4).is_ok());
  EXPECT_EQ(gc[head->overflow_index()], 0u);
  const uint32_t P = nets::pred_row_floats(spec->classes);
  for (int l = 3; l >= 0; --l) {
    const nets::HeadLevelDump& d = head->dumps()[l];
    const std::string L = std::to_string(l);
    if (l < 3) {
      std::vector<uint64_t> us;
      auto want_uc = test::load_i32(dump("head_level" + L + "_union_coords"), &us);
      const uint32_t nu = gc[d.union_count];
      ASSERT_EQ(nu, us[0]) << "level " << l << " union rows";
      std::vector<int32_t> uc(size_t(nu) * 4);
      ASSERT_TRUE((*graph)->download(d.union_coords, uc.data(), uc.size() * 4).is_ok());
      ASSERT_EQ(test::coords3(uc, nu), want_uc) << "level " << l << " union coordinates";
      test::NpyF32 want_ps = test::load_f32(dump("head_level" + L + "_prune_score"));
      std::vector<float> ps(nu);
      ASSERT_TRUE((*graph)->download(d.prune_score, ps.data(), ps.size() * 4).is_ok());
      EXPECT_PARITY(ps, want_ps.data, 1e-8, 2e-3) << "level " << l << " prune score";
      auto want_keep = test::load_u8(dump("head_level" + L + "_keep"));
      std::vector<uint32_t> keep(nu);
      ASSERT_TRUE((*graph)->download(d.keep, keep.data(), keep.size() * 4).is_ok());
      size_t differ = 0;
      for (uint32_t i = 0; i < nu; ++i) differ += (keep[i] != 0) != (want_keep[i] != 0);
      EXPECT_EQ(differ, 0u) << "level " << l << " prune decisions";
    }
    std::vector<uint64_t> hs;
    auto want_c = test::load_i32(dump("head_level" + L + "_coords"), &hs);
    const uint32_t nr = gc[d.rows_count];
    ASSERT_EQ(nr, hs[0]) << "level " << l << " head rows";
    std::vector<int32_t> hc(size_t(nr) * 4);
    ASSERT_TRUE((*graph)->download(d.coords, hc.data(), hc.size() * 4).is_ok());
    ASSERT_EQ(test::coords3(hc, nr), want_c) << "level " << l << " head coordinates";
    std::vector<float> pred(size_t(nr) * P);
    ASSERT_TRUE((*graph)->download(d.pred, pred.data(), pred.size() * 4).is_ok());
    test::NpyF32 want_center = test::load_f32(dump("head_level" + L + "_center"));
    test::NpyF32 want_reg = test::load_f32(dump("head_level" + L + "_reg"));
    test::NpyF32 want_cls = test::load_f32(dump("head_level" + L + "_cls"));
    std::vector<float> center(nr), reg(size_t(nr) * 12), cls(size_t(nr) * spec->classes);
    for (uint32_t r = 0; r < nr; ++r) {
      center[r] = pred[size_t(r) * P + nets::kPredCenter];
      for (int k = 0; k < 12; ++k) reg[size_t(r) * 12 + k] = pred[size_t(r) * P + nets::kPredReg + k];
      for (uint32_t c = 0; c < spec->classes; ++c) cls[size_t(r) * spec->classes + c] = pred[size_t(r) * P + nets::kPredCls + c];
    }
    EXPECT_PARITY(center, want_center.data, 1e-8, 2e-3) << "level " << l << " centerness";
    EXPECT_PARITY(reg, want_reg.data, 1e-8, 2e-3) << "level " << l << " regression";
    EXPECT_PARITY(cls, want_cls.data, 1e-8, 2e-3) << "level " << l << " class logits";
  }
}

}  // namespace
}  // namespace ep
