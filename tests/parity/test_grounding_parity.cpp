// Parity of the grounding network on the device with the PyTorch reference (tools/reference/
// ground.py), on real views of ../shared/data with a seeded tiny random checkpoint converted to
// a model file: the MinkNeck's tokens from the reference's fused levels, the text encoder from
// the prompts' ids, and the decoder from the reference's visual tokens and text features
// (selected queries, every layer's queries and boxes, the scores, the same top-1 box). And the
// whole Grounder: many prompts of different lengths after start-up allocate nothing. The
// fixture (make_grounding_fixture.py) writes the reference's dumps; EP_GROUNDING_DIR points at
// them.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "embodied/core/alloc_stats.h"
#include "embodied/model/model_file.h"
#include "embodied/nets/ground_decoder.h"
#include "embodied/nets/mink_neck.h"
#include "embodied/nets/text_encoder.h"
#include "fused_levels.h"
#include "model_fixture.h"
#include "npy_rows.h"
#include "embodied/ops/embedding.h"
#include "embodied/ops/ground_boxes.h"
#include "embodied/ops/kernel_map.h"
#include "embodied/perception/grounder.h"
#include "embodied/perception/model_source.h"
#include "support/parity.h"
#include "support/vk_fixture.h"

namespace ep {
namespace {

namespace fs = std::filesystem;
constexpr float kInf = std::numeric_limits<float>::infinity();

uint32_t bucket_of(uint32_t n) {
  for (uint32_t b : {8u, 16u, 32u, 64u, 128u}) {
    if (n <= b) return b;
  }
  return 256;
}

class GroundingParity : public test::ModelFixtureTest {
 protected:
  void SetUp() override { open_fixture("EP_GROUNDING_DIR", "tiny.epm"); }
  std::vector<std::string> prompt_dirs() const {
    std::vector<std::string> out;
    for (int i = 0; fs::exists(dir_ + "/dump/prompt_" + std::string(i < 10 ? "0" : "") + std::to_string(i)); ++i) {
      out.push_back(std::string("prompt_") + (i < 10 ? "0" : "") + std::to_string(i));
    }
    return out;
  }
};

// The reference's fused levels through the MinkNeck: per level the same rows and features.
TEST_F(GroundingParity, NeckTokensMatchReference) {
  auto spec = nets::infer_mink_neck_spec(*source_);
  ASSERT_TRUE(spec.has_value()) << spec.status().message();
  vk::GraphBuilder g(test::device(), test::kernels());
  nets::WeightStore store;
  nets::CountSlots slots;
  const uint32_t overflow = slots.take();
  test::FusedLevels fused;
  test::load_fused_levels(dir_ + "/dump", g, slots, &fused);
  std::array<nets::SparseTensor, 4>& levels = fused.levels;
  const std::array<uint32_t, 4>& rows = fused.rows;
  auto neck = nets::MinkNeck::load(g, store, *source_, *spec, levels, slots, false);
  ASSERT_TRUE(neck.has_value()) << neck.status().message();
  const uint32_t D = spec->out_channels, T = neck->token_capacity();
  auto tf = g.tensor("tokens", uint64_t(T) * D * 4, vk::MemoryCategory::kState);
  auto tco = g.tensor("token coords", uint64_t(T) * 16, vk::MemoryCategory::kState);
  std::vector<uint32_t> counts(slots.size() + 8, 0);
  for (int l = 0; l < 4; ++l) counts[levels[l].count_index] = rows[l];
  auto tc = g.tensor("counts", counts.size() * 4, vk::MemoryCategory::kState, counts.data());
  for (int l = 0; l < 4; ++l) {
    ASSERT_TRUE(ops::record_index_rows(g, levels[l].coords, levels[l].capacity, levels[l].table, tc, levels[l].count_index,
                                       overflow).is_ok());
  }
  ASSERT_TRUE(neck->record(g, levels, tc, tf, tco).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());
  std::vector<uint32_t> gc(counts.size());
  ASSERT_TRUE((*graph)->download(tc, gc.data(), gc.size() * 4).is_ok());
  EXPECT_EQ(gc[neck->top_down().overflow_index()], 0u);
  std::vector<float> feats(uint64_t(T) * D);
  std::vector<int32_t> coords(uint64_t(T) * 4);
  ASSERT_TRUE((*graph)->download(tf, feats.data(), feats.size() * 4).is_ok());
  ASSERT_TRUE((*graph)->download(tco, coords.data(), coords.size() * 4).is_ok());
  for (int l = 3; l >= 0; --l) {
    const std::string L = std::to_string(l);
    std::vector<uint64_t> s;
    auto want_c = test::load_i32(dump("neck_level" + L + "_coords"), &s);
    test::NpyF32 want_f = test::load_f32(dump("neck_level" + L + "_out_feats"));
    const uint32_t n = gc[neck->count_index(l)];
    ASSERT_EQ(n, s[0]) << "level " << l << " rows";
    EXPECT_LE(n, l < 3 ? 1000u : n) << "level " << l;
    const uint32_t b = neck->base(l);
    std::vector<int32_t> c(coords.begin() + size_t(b) * 4, coords.begin() + size_t(b + n) * 4);
    ASSERT_EQ(test::coords3(c, n), want_c) << "level " << l << " coordinates";
    std::vector<float> f(feats.begin() + size_t(b) * D, feats.begin() + size_t(b + n) * D);
    // fp32 through ~40 sparse layers in another summation order, as the detection head.
    EXPECT_PARITY(f, want_f.data, 1e-8, 2e-3) << "level " << l << " out_block features";
  }
}

// Each prompt's ids through RoBERTa + text_feat_map, padded to its bucket.
TEST_F(GroundingParity, TextEncoderMatchesReference) {
  auto spec = nets::infer_text_encoder_spec(*source_);
  ASSERT_TRUE(spec.has_value()) << spec.status().message();
  const auto dirs = prompt_dirs();
  ASSERT_FALSE(dirs.empty());
  for (const std::string& p : dirs) {
    std::vector<uint64_t> s;
    auto ids = test::load_i32(dump(p + "/tokens"), &s);
    const uint32_t n = uint32_t(s[0]), rows = bucket_of(n);
    vk::GraphBuilder g(test::device(), test::kernels());
    nets::WeightStore store;
    auto enc = nets::TextEncoder::load(g, store, *source_, *spec);
    ASSERT_TRUE(enc.has_value()) << enc.status().message();
    std::vector<uint32_t> words(2 * rows, 1);
    std::vector<float> mask(rows, -kInf);
    for (uint32_t t = 0; t < n; ++t) words[t] = uint32_t(ids[t]), mask[t] = 0.f;
    ops::roberta_position_ids(words.data(), rows, 1, words.data() + rows);
    auto tid = g.tensor("ids", words.size() * 4, vk::MemoryCategory::kState, words.data());
    auto tm = g.tensor("mask", mask.size() * 4, vk::MemoryCategory::kState, mask.data());
    auto tf = g.tensor("features", uint64_t(rows) * spec->out_dims * 4, vk::MemoryCategory::kState);
    auto th = g.tensor("hidden", uint64_t(rows) * spec->hidden * 4, vk::MemoryCategory::kState);
    ASSERT_TRUE(enc->record(g, rows, tid, tm, tf, th).is_ok());
    auto graph = g.build();
    ASSERT_TRUE(graph.has_value()) << graph.status().message();
    ASSERT_TRUE((*graph)->run(0).is_ok());
    std::vector<float> f(uint64_t(rows) * spec->out_dims), h(uint64_t(rows) * spec->hidden);
    ASSERT_TRUE((*graph)->download(tf, f.data(), f.size() * 4).is_ok());
    ASSERT_TRUE((*graph)->download(th, h.data(), h.size() * 4).is_ok());
    f.resize(size_t(n) * spec->out_dims);
    h.resize(size_t(n) * spec->hidden);
    test::NpyF32 want_h = test::load_f32(dump(p + "/text_layer" + std::to_string(spec->layers - 1)));
    test::NpyF32 want_f = test::load_f32(dump(p + "/text_feats"));
    // fp32 through 12 post-norm layers; the padded keys are masked exactly.
    EXPECT_PARITY(h, want_h.data, 1e-9, 2e-4) << p << " (" << n << " ids in " << rows << ") last hidden state";
    EXPECT_PARITY(f, want_f.data, 1e-9, 2e-4) << p << " text features";
  }
}

// The reference's visual tokens and text features through the device decoder.
TEST_F(GroundingParity, DecoderMatchesReference) {
  auto spec = nets::infer_ground_decoder_spec(*source_);
  ASSERT_TRUE(spec.has_value()) << spec.status().message();
  test::NpyF32 vf = test::load_f32(dump("visual_feats"));
  std::vector<uint64_t> cs;
  auto vc = test::load_i32(dump("visual_coords"), &cs);
  test::NpyF32 want_kp = test::load_f32(dump("key_pos"));
  const uint32_t n = uint32_t(cs[0]), D = spec->dims, N = (n + 3) / 4 * 4 + 8;  // masked rows at the end
  spec->tokens = N;
  spec->debug = true;
  auto c4 = test::coords4(vc, n, N);
  auto f4 = test::pad_rows(vf.data, n, D, N);
  std::vector<float> vmask(N, -kInf);
  std::fill(vmask.begin(), vmask.begin() + n, 0.f);
  for (const std::string& p : prompt_dirs()) {
    std::vector<uint64_t> s;
    auto ids = test::load_i32(dump(p + "/tokens"), &s);
    const uint32_t len = uint32_t(s[0]), rows = bucket_of(len);
    test::NpyF32 text = test::load_f32(dump(p + "/text_feats"));
    std::vector<float> t(uint64_t(rows) * D, 0.f), tmask(rows, -kInf);
    std::copy(text.data.begin(), text.data.end(), t.begin());
    std::fill(tmask.begin(), tmask.begin() + len, 0.f);
    vk::GraphBuilder g(test::device(), test::kernels());
    nets::WeightStore store;
    nets::CountSlots slots;
    auto dec = nets::GroundDecoder::load(g, store, *source_, *spec, slots);
    ASSERT_TRUE(dec.has_value()) << dec.status().message();
    const uint32_t Q = dec->queries();
    const bool quirk = len == Q;
    auto tfe = g.tensor("tokens", f4.size() * 4, vk::MemoryCategory::kState, f4.data());
    auto tco = g.tensor("token coords", c4.size() * 4, vk::MemoryCategory::kState, c4.data());
    auto tvm = g.tensor("visual mask", vmask.size() * 4, vk::MemoryCategory::kState, vmask.data());
    auto ttx = g.tensor("text", t.size() * 4, vk::MemoryCategory::kState, t.data());
    auto ttm = g.tensor("text mask", tmask.size() * 4, vk::MemoryCategory::kState, tmask.data());
    std::vector<uint32_t> counts(slots.size() + 4, 0);
    auto tc = g.tensor("counts", counts.size() * 4, vk::MemoryCategory::kState, counts.data());
    ASSERT_TRUE(dec->record_scene(g, tfe, tco).is_ok());
    ASSERT_TRUE(dec->record_prompt(g, rows, ttx, ttm, tvm, quirk, tc).is_ok());
    auto graph = g.build();
    ASSERT_TRUE(graph.has_value()) << graph.status().message();
    ASSERT_TRUE((*graph)->run(0).is_ok());
    vk::Graph& G = **graph;
    std::vector<uint32_t> gc(counts.size());
    ASSERT_TRUE(G.download(tc, gc.data(), gc.size() * 4).is_ok());
    if (p == prompt_dirs().front()) {
      std::vector<float> kp(uint64_t(N) * D);
      ASSERT_TRUE(G.download(dec->key_pos(), kp.data(), kp.size() * 4).is_ok());
      kp.resize(size_t(n) * D);
      EXPECT_PARITY(kp, want_kp.data, 1e-10, 1e-4) << "key positions";
    }
    // Query selection: the same scores and the same set of tokens.
    std::vector<float> enc(N);
    ASSERT_TRUE(G.download(dec->debug_enc_scores(), enc.data(), enc.size() * 4).is_ok());
    for (uint32_t r = n; r < N; ++r) EXPECT_EQ(enc[r], -kInf) << "masked row " << r;
    enc.resize(n);
    test::NpyF32 want_enc = test::load_f32(dump(p + "/enc_scores"));
    EXPECT_PARITY(enc, want_enc.data, 1e-10, 1e-4) << p << " selection scores";
    const uint32_t selected = gc[dec->outputs().selected_index];
    ASSERT_EQ(selected, Q) << p;
    std::vector<uint32_t> src(Q);
    ASSERT_TRUE(G.read(dec->outputs().source, src.data(), uint64_t(Q) * 4).is_ok());
    auto want_idx = test::load_i32(dump(p + "/query_index"));
    std::map<uint32_t, uint32_t> ref_row;  // token -> row of the reference's query order
    for (uint32_t j = 0; j < want_idx.size(); ++j) ref_row[uint32_t(want_idx[j])] = j;
    uint32_t missing = 0;
    for (uint32_t q = 0; q < Q; ++q) missing += ref_row.count(src[q]) ? 0 : 1;
    ASSERT_EQ(missing, 0u) << p << ": selected tokens differ from the reference's";
    // Every layer's queries and boxes, rows matched by token.
    auto reorder = [&](const std::vector<float>& got, uint32_t width) {
      std::vector<float> out(size_t(Q) * width);
      for (uint32_t q = 0; q < Q; ++q) std::copy_n(got.begin() + size_t(q) * width, width, out.begin() + size_t(ref_row[src[q]]) * width);
      return out;
    };
    auto boxes9 = [&](const std::vector<float>& b12) {
      std::vector<float> out(size_t(Q) * 9);
      for (uint32_t q = 0; q < Q; ++q) std::copy_n(b12.begin() + size_t(q) * 12, 9, out.begin() + size_t(q) * 9);
      return out;
    };
    std::vector<float> b(size_t(Q) * 12);
    ASSERT_TRUE(G.download(dec->debug_init_boxes(), b.data(), b.size() * 4).is_ok());
    EXPECT_PARITY(boxes9(reorder(b, 12)), test::load_f32(dump(p + "/query_init_boxes")).data, 1e-10, 1e-4) << p << " initial boxes";
    for (uint32_t l = 0; l < spec->layers; ++l) {
      std::vector<float> q(size_t(Q) * D);
      ASSERT_TRUE(G.download(dec->debug_query()[l], q.data(), q.size() * 4).is_ok());
      ASSERT_TRUE(G.download(dec->debug_boxes()[l], b.data(), b.size() * 4).is_ok());
      const std::string L = std::to_string(l);
      // fp32, post-norm layers over 256 queries and ~2600 keys, another summation order.
      EXPECT_PARITY(reorder(q, D), test::load_f32(dump(p + "/decoder_layer" + L + "_query")).data, 1e-9, 5e-4)
          << p << " layer " << l << " queries";
      EXPECT_PARITY(boxes9(reorder(b, 12)), test::load_f32(dump(p + "/decoder_layer" + L + "_boxes")).data, 1e-9, 5e-4)
          << p << " layer " << l << " boxes";
    }
    // Scores and the answer.
    std::vector<float> logits(Q);
    ASSERT_TRUE(G.read(dec->outputs().scores, logits.data(), uint64_t(Q) * 4).is_ok());
    std::vector<float> sc(Q);
    for (uint32_t q = 0; q < Q; ++q) sc[q] = 1.f / (1.f + std::exp(-logits[q]));
    std::vector<float> score_by_ref(Q);
    for (uint32_t q = 0; q < Q; ++q) score_by_ref[ref_row[src[q]]] = sc[q];
    test::NpyF32 want_scores = test::load_f32(dump(p + "/scores"));
    EXPECT_PARITY(score_by_ref, want_scores.data, 1e-10, 1e-5) << p << " scores";
    const uint32_t best = uint32_t(std::max_element(sc.begin(), sc.end()) - sc.begin());
    auto order = test::load_i32(dump(p + "/order"));
    EXPECT_EQ(src[best], uint32_t(want_idx[order[0]])) << p << ": a different top-1 token";
  }
}

// The whole Grounder on frames with explicit points: many prompts of different lengths after
// start-up allocate nothing and create no Vulkan object.
TEST_F(GroundingParity, ManyPromptsAllocateNothing) {
  test::NpyF32 pts = test::load_f32(dump("points"));
  perception::GrounderCapacities cap;
  cap.scene.window_views = 2;
  cap.scene.image_width = 64;
  cap.scene.image_height = 48;
  cap.scene.points_per_frame = 12000;
  cap.scene.voxels = 30000;
  cap.scene.surface_m2 = 40.f;
  cap.neck_rows = 40000;
  perception::GrounderOptions opt;
  opt.explicit_points = true;
  auto gr = perception::Grounder::create(test::device(), test::kernels(), *model_, perception::DetectionMode::kContinuous,
                                         cap, opt);
  ASSERT_TRUE(gr.has_value()) << gr.status().message();
  std::vector<uint8_t> bgr(64 * 48 * 3);
  for (size_t i = 0; i < bgr.size(); ++i) bgr[i] = uint8_t((i * 37) % 251);
  perception::FrameInput f;
  f.bgr = bgr.data();
  f.width = 64;
  f.height = 48;
  f.stride = 64 * 3;
  f.cam2img = {50, 0, 32, 0, 0, 50, 24, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  f.depth_cam2img = f.cam2img;
  f.cam2global = {1, 0, 0, 0, 0, 0, 1, -2, 0, -1, 0, 1, 0, 0, 0, 1};
  const uint32_t per = std::min<uint32_t>(10000, uint32_t(pts.shape[0]));
  f.points = pts.data.data();
  f.point_count = per;
  ASSERT_TRUE((*gr)->ground("too early").status().code() == StatusCode::kFailedPrecondition);
  ASSERT_TRUE((*gr)->push_frame(f).is_ok());
  EXPECT_GT((*gr)->visual_tokens(), 0u);
  // Warm-up: every bucket once (pipelines are created at build; this is the first submit).
  std::vector<std::string> prompts;
  for (uint32_t words : {1u, 3u, 6u, 14u, 30u, 62u, 120u, 300u}) {
    std::string s = "find";
    for (uint32_t w = 0; w < words; ++w) s += (w % 3 == 0) ? " the chair" : (w % 3 == 1) ? " near" : " a table";
    prompts.push_back(s);
  }
  for (const std::string& p : prompts) ASSERT_TRUE((*gr)->ground(p).has_value());
  alloc::register_project_thread();
  const auto vk_before = test::device().creation_counts();
  const alloc::Counts before = alloc::snapshot();
  uint32_t answered = 0, truncated = 0;
  for (int round = 0; round < 4; ++round) {
    for (const std::string& p : prompts) {
      auto r = (*gr)->ground(p);
      ASSERT_TRUE(r.has_value()) << r.status().message();
      answered += (*r)->found ? 1 : 0;
      truncated += (*r)->truncated ? 1 : 0;
      EXPECT_EQ((*r)->tokens.front(), 0);
      EXPECT_EQ((*r)->tokens.back(), 2);
    }
    auto bad = (*gr)->ground("bad \xff prompt");
    EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
  }
  const alloc::Counts used = alloc::difference(alloc::snapshot(), before);
  if (alloc::hooks_installed()) {
    EXPECT_EQ(used.project(), 0u) << "heap allocations while grounding";
  }
  const auto vk_after = test::device().creation_counts();
  EXPECT_EQ(std::memcmp(&vk_before, &vk_after, sizeof(vk_before)), 0) << "Vulkan objects created while grounding";
  EXPECT_EQ(answered, 4u * prompts.size());
  EXPECT_EQ(truncated, 4u);  // the 300-word prompt
  // The scene state changes with the next frame; prompts still answer.
  ASSERT_TRUE((*gr)->push_frame(f).is_ok());
  EXPECT_TRUE((*gr)->ground(prompts[2]).has_value());
}

}  // namespace
}  // namespace ep
