// Parity of the sparse ops the FCAF3D head is built from: generative transposed convolution,
// union, row indexing, top-k selection, compaction, and the row / prune scores.
#include <gtest/gtest.h>

#include <cstring>
#include <map>
#include <random>
#include <set>
#include <vector>

#include "embodied/ops/compact_rows.h"
#include "embodied/ops/generative_conv.h"
#include "embodied/ops/head_scores.h"
#include "embodied/ops/prefix_scan.h"
#include "embodied/ops/sparse_union.h"
#include "embodied/ops/topk_select.h"
#include "embodied/ops/voxel_hash.h"
#include "support/parity.h"
#include "support/vk_fixture.h"

namespace ep::ops {
namespace {

std::vector<Coord> random_coords(uint32_t n, int32_t stride, uint32_t seed, int range = 20) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> u(-range, range);
  std::set<Coord> seen;
  std::vector<Coord> out;
  while (out.size() < n) {
    Coord c{u(rng) * stride, u(rng) * stride, u(rng) * stride};
    if (seen.insert(c).second) out.push_back(c);
  }
  return out;
}

std::vector<int32_t> to_ivec4(const std::vector<Coord>& c, size_t capacity) {
  std::vector<int32_t> v(capacity * 4, 0);
  for (size_t i = 0; i < c.size(); ++i)
    for (int a = 0; a < 3; ++a) v[i * 4 + a] = c[i][a];
  return v;
}

std::vector<float> pad(const std::vector<float>& v, size_t rows, uint32_t c, size_t capacity) {
  const uint32_t c4 = (c + 3) / 4;
  std::vector<float> out(capacity * c4 * 4, 0.f);
  for (size_t r = 0; r < rows; ++r)
    for (uint32_t i = 0; i < c; ++i) out[r * c4 * 4 + i] = v[r * c + i];
  return out;
}

std::vector<float> unpad(const std::vector<float>& v, size_t rows, uint32_t c) {
  const uint32_t c4 = (c + 3) / 4;
  std::vector<float> out(rows * c);
  for (size_t r = 0; r < rows; ++r)
    for (uint32_t i = 0; i < c; ++i) out[r * c + i] = v[r * c4 * 4 + i];
  return out;
}

VoxelTable table(vk::GraphBuilder& g, uint32_t rows) {
  VoxelTable t;
  t.slots = voxel_table_slots(rows, rows);
  t.keys = g.tensor("keys", VoxelTable::key_bytes(t.slots), vk::MemoryCategory::kState);
  t.vals = g.tensor("vals", VoxelTable::word_bytes(t.slots), vk::MemoryCategory::kState);
  t.rows = g.tensor("rows", VoxelTable::word_bytes(t.slots), vk::MemoryCategory::kState);
  return t;
}

class HeadOps : public test::VkTest {};

// Every tile of the generative convolution (a partial last output block and rows past the
// last full tile included), through texel and storage buffers, with shared and plain weights.
struct GenerativeCase {
  uint32_t cin, cout, tile_rows, tile_ocv;
  bool texel, shared;
};

class GenerativeConvParity : public test::VkTest, public ::testing::WithParamInterface<GenerativeCase> {};

TEST_P(GenerativeConvParity, MatchesReference) {
  const GenerativeCase k = GetParam();
  const uint32_t rows = 77, cap = 96, cin = k.cin, cout = k.cout;
  GenerativeConvParams p{cin, cout, Activation::kElu, cap, 0, 1, 16, 0, 1};
  p.tile_rows = k.tile_rows;
  p.tile_ocv = k.tile_ocv;
  p.texel = k.texel;
  p.shared_weights = k.shared;
  auto coords = random_coords(rows, 16, 1);
  auto x = test::random_floats(size_t(rows) * cin, 2), w = test::random_floats(8 * cin * cout, 3, -0.4f, 0.4f);
  auto b = test::random_floats(cout, 4);
  std::vector<float> want(size_t(rows) * 8 * cout);
  auto c4in = to_ivec4(coords, rows);
  std::vector<int32_t> want_coords(size_t(rows) * 8 * 4);
  generative_conv_reference(p, rows, x.data(), c4in.data(), w.data(), b.data(), want.data(), want_coords.data());
  std::vector<float> pw(generative_conv_packed_weight_floats(p)), pb(generative_conv_packed_bias_floats(p));
  ASSERT_TRUE(pack_generative_conv_weights(p, w.data(), b.data(), pw, pb).is_ok());
  std::vector<uint32_t> counts = {rows, 0};
  auto xin = pad(x, rows, cin, cap);
  auto cin_dev = to_ivec4(coords, cap);
  const uint32_t c4out = (cout + 3) / 4;
  vk::GraphBuilder g(test::device(), test::kernels());
  auto tc = g.tensor("counts", 8, vk::MemoryCategory::kState, counts.data());
  auto tx = g.tensor("x", xin.size() * 4, vk::MemoryCategory::kState, xin.data());
  auto tcoords = g.tensor("coords", cin_dev.size() * 4, vk::MemoryCategory::kState, cin_dev.data());
  auto tw = g.tensor("w", pw.size() * 4, vk::MemoryCategory::kState, pw.data());
  auto tb = g.tensor("b", pb.size() * 4, vk::MemoryCategory::kState, pb.data());
  test::GuardedBuffer gout(g, "out", size_t(cap) * 8 * c4out * 4), gco(g, "child coords", size_t(cap) * 8 * 4);
  ASSERT_TRUE(record_generative_conv(g, p, tx, tcoords, tw, tb, gout.view(), gco.view(), tc).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());
  std::vector<uint32_t> got_counts(2);
  ASSERT_TRUE((*graph)->download(tc, got_counts.data(), 8).is_ok());
  EXPECT_EQ(got_counts[1], rows * 8);
  auto got = unpad(gout.read(**graph), size_t(rows) * 8, cout);
  EXPECT_PARITY(got, want, 1e-11, 1e-5);
  auto gc = gco.read(**graph);
  for (size_t i = 0; i < want_coords.size(); ++i) {
    int32_t v;
    std::memcpy(&v, &gc[i], 4);
    ASSERT_EQ(v, want_coords[i]) << i;
  }
  EXPECT_TRUE(gout.guards_intact(**graph));
  EXPECT_TRUE(gco.guards_intact(**graph));
}

std::vector<GenerativeCase> generative_cases(bool texel) {
  std::vector<GenerativeCase> out;
  for (bool shared : {true, false}) {
    out.push_back({12, 10, 0, 0, texel, shared});  // automatic: 2 x 2
    out.push_back({20, 40, 0, 0, texel, shared});  // automatic: 4 x 8, a partial second block
    out.push_back({16, 16, 0, 0, texel, shared});  // automatic: 4 x 4
    out.push_back({8, 4, 0, 0, texel, shared});    // automatic: 4 x 1
    out.push_back({24, 32, 2, 2, texel, shared});  // forced 2 x 2 on a wide output
  }
  return out;
}
INSTANTIATE_TEST_SUITE_P(Texel, GenerativeConvParity, ::testing::ValuesIn(generative_cases(true)));
INSTANTIATE_TEST_SUITE_P(Storage, GenerativeConvParity, ::testing::ValuesIn(generative_cases(false)));

TEST_F(HeadOps, UnionKeepsBackboneRowsFirstAndSumsOverlaps) {
  const uint32_t na = 300, nb = 400, cap_a = 320, cap_b = 420, cap_u = 800, c = 6;
  auto a = random_coords(na, 2, 5, 12);
  auto b_extra = random_coords(nb, 2, 6, 12);  // overlaps a in places
  auto fa = test::random_floats(size_t(na) * c, 7), fb = test::random_floats(size_t(nb) * c, 8);
  std::vector<Coord> uc;
  std::vector<float> uf;
  sparse_union_reference(c, a, fa, b_extra, fb, &uc, &uf);
  ASSERT_GT(uc.size(), na);
  ASSERT_LT(uc.size(), size_t(na) + nb);  // the sets do overlap
  std::vector<uint32_t> counts = {0, nb, 0, 0, 0, 0, 0};  // a rows (by index), b rows, union, new, overflow, overflow2
  vk::GraphBuilder g(test::device(), test::kernels());
  auto a4 = to_ivec4(a, cap_a), b4 = to_ivec4(b_extra, cap_b);
  auto fa4 = pad(fa, na, c, cap_a), fb4 = pad(fb, nb, c, cap_b);
  auto ta = g.tensor("a coords", a4.size() * 4, vk::MemoryCategory::kState, a4.data());
  auto tfa = g.tensor("a feats", fa4.size() * 4, vk::MemoryCategory::kState, fa4.data());
  auto tb = g.tensor("b coords", b4.size() * 4, vk::MemoryCategory::kState, b4.data());
  auto tfb = g.tensor("b feats", fb4.size() * 4, vk::MemoryCategory::kState, fb4.data());
  counts[0] = na;
  auto tc = g.tensor("counts", counts.size() * 4, vk::MemoryCategory::kState, counts.data());
  VoxelTable at = table(g, cap_a);
  ASSERT_TRUE(record_index_rows(g, ta, cap_a, at, tc, 0, 5).is_ok());
  SparseUnionScratch s{g.tensor("dest", cap_b * 4, vk::MemoryCategory::kActivations),
                       g.tensor("flags", cap_b * 4, vk::MemoryCategory::kActivations),
                       g.tensor("prefix", cap_b * 4, vk::MemoryCategory::kActivations),
                       g.tensor("blocks", prefix_scan_scratch_bytes(cap_b), vk::MemoryCategory::kActivations)};
  auto tuc = g.tensor("u coords", cap_u * 16, vk::MemoryCategory::kState);
  test::GuardedBuffer guf(g, "u feats", size_t(cap_u) * 8);
  SparseUnionParams p{c, cap_a, cap_b, cap_u, 0, 1, 2, 3, 4};
  ASSERT_TRUE(record_sparse_union(g, p, ta, tfa, at, tb, tfb, s, tuc, guf.view(), tc).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());
  std::vector<uint32_t> got_counts(counts.size());
  ASSERT_TRUE((*graph)->download(tc, got_counts.data(), got_counts.size() * 4).is_ok());
  ASSERT_EQ(got_counts[2], uc.size());
  EXPECT_EQ(got_counts[4], 0u);
  EXPECT_EQ(got_counts[5], 0u);
  std::vector<int32_t> got_c(uc.size() * 4);
  ASSERT_TRUE((*graph)->download(tuc, got_c.data(), got_c.size() * 4).is_ok());
  for (size_t r = 0; r < uc.size(); ++r)
    for (int ax = 0; ax < 3; ++ax) ASSERT_EQ(got_c[r * 4 + ax], uc[r][ax]) << r;
  auto got_f = unpad(guf.read(**graph), uc.size(), c);
  EXPECT_PARITY(got_f, uf, 0.0, 0.0);  // one addition per row: exact
  EXPECT_TRUE(guf.guards_intact(**graph));
}

struct TopKCase {
  uint32_t n, k;
  bool ties;
};
class TopKParity : public test::VkTest, public ::testing::WithParamInterface<TopKCase> {};

TEST_P(TopKParity, KeepsTheKLargestWithTiesToLowerRows) {
  const TopKCase tc_ = GetParam();
  const uint32_t cap = tc_.n + 37;
  std::mt19937 rng(tc_.n);
  std::vector<float> scores(tc_.n);
  std::uniform_real_distribution<float> u(-5.f, 5.f);
  for (float& s : scores) s = tc_.ties ? float(int(u(rng))) * 0.5f : u(rng);
  if (!scores.empty()) scores[0] = -0.f;
  if (scores.size() > 3) scores[3] = 0.f;
  std::vector<uint32_t> want;
  topk_select_reference(scores, tc_.k, &want);
  std::vector<float> padded(cap, 0.f);
  std::copy(scores.begin(), scores.end(), padded.begin());
  std::vector<uint32_t> counts = {tc_.n, 0, 0, 0};
  vk::GraphBuilder g(test::device(), test::kernels());
  auto ts = g.tensor("scores", cap * 4, vk::MemoryCategory::kState, padded.data());
  auto tc = g.tensor("counts", 16, vk::MemoryCategory::kState, counts.data());
  TopKScratch s{g.tensor("hist", TopKScratch::hist_state_bytes(), vk::MemoryCategory::kActivations),
                g.tensor("equal", cap * 4, vk::MemoryCategory::kActivations),
                g.tensor("equal prefix", cap * 4, vk::MemoryCategory::kActivations),
                g.tensor("blocks", prefix_scan_scratch_bytes(cap), vk::MemoryCategory::kActivations)};
  auto keep = g.tensor("keep", cap * 4, vk::MemoryCategory::kState);
  auto kept_prefix = g.tensor("kept prefix", cap * 4, vk::MemoryCategory::kActivations);
  // Compaction of the kept rows' coordinates (the row index as x) checks the pruning path.
  std::vector<int32_t> rows4(size_t(cap) * 4, 0);
  for (uint32_t i = 0; i < cap; ++i) rows4[i * 4] = int32_t(i);
  auto trows = g.tensor("row coords", rows4.size() * 4, vk::MemoryCategory::kState, rows4.data());
  auto tout = g.tensor("kept coords", rows4.size() * 4, vk::MemoryCategory::kState);
  auto tsrc = g.tensor("kept source", cap * 4, vk::MemoryCategory::kState);
  ASSERT_TRUE(record_topk_select(g, {tc_.k, cap, 0, 1}, ts, s, keep, tc).is_ok());
  ASSERT_TRUE(record_compact_rows(g, {0, cap, cap, 0, 2, 3}, keep, kept_prefix, s.scan_blocks, trows, {}, tout, {},
                                  tsrc, tc).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());
  std::vector<uint32_t> got(cap);
  ASSERT_TRUE((*graph)->download(keep, got.data(), cap * 4).is_ok());
  for (uint32_t i = 0; i < tc_.n; ++i) ASSERT_EQ(got[i], want[i]) << "row " << i;
  std::vector<uint32_t> got_counts(4), src(cap);
  ASSERT_TRUE((*graph)->download(tc, got_counts.data(), 16).is_ok());
  ASSERT_TRUE((*graph)->download(tsrc, src.data(), cap * 4).is_ok());
  const uint32_t kept = std::min(tc_.n, tc_.k);
  ASSERT_EQ(got_counts[2], kept);
  uint32_t j = 0;
  for (uint32_t i = 0; i < tc_.n; ++i) {
    if (want[i]) {
      ASSERT_EQ(src[j++], i);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Ops, TopKParity,
                         ::testing::Values(TopKCase{10, 20, false}, TopKCase{1000, 1000, false}, TopKCase{1001, 1000, false},
                                           TopKCase{5000, 123, false}, TopKCase{5000, 2000, true}, TopKCase{3000, 1, true},
                                           TopKCase{70000, 20000, true}));

TEST_F(HeadOps, RowAndPruneScoresMatchReference) {
  const uint32_t rows = 150, cap = 160, classes = 19, row_floats = 36;  // 1 + 12 + 19 = 32, padded
  auto pred = test::random_floats(size_t(cap) * row_floats, 9, -6.f, 3.f);
  RowScoreParams rp{cap, 0, row_floats, 13, classes};
  std::vector<float> want_max(rows), want_key(rows);
  row_scores_reference(rp, rows, pred.data(), want_max.data(), want_key.data());
  // Coarse rows at stride 32 and their scores; queries at stride 16 (children of coarse rows
  // and some without coarse neighbours).
  auto coarse = random_coords(40, 32, 10, 4);
  std::map<Coord, uint32_t> coarse_map;
  for (uint32_t r = 0; r < coarse.size(); ++r) coarse_map[coarse[r]] = r;
  auto coarse_score = test::random_floats(coarse.size(), 11, -4.f, 1.f);
  std::vector<Coord> query;
  for (uint32_t r = 0; r < 20; ++r)
    for (int k = 0; k < 8; ++k) query.push_back({coarse[r][0] + 16 * (k & 1), coarse[r][1] + 16 * ((k >> 1) & 1), coarse[r][2] + 16 * (k >> 2)});
  query.push_back({1000 * 16, 0, 0});
  std::vector<float> want_prune;
  prune_scores_reference(32, query, coarse_map, coarse_score, &want_prune);
  const uint32_t qcap = uint32_t(query.size()) + 10, ccap = 48;
  std::vector<uint32_t> counts = {rows, uint32_t(coarse.size()), uint32_t(query.size()), 0};
  vk::GraphBuilder g(test::device(), test::kernels());
  auto tc = g.tensor("counts", 16, vk::MemoryCategory::kState, counts.data());
  auto tp = g.tensor("pred", pred.size() * 4, vk::MemoryCategory::kState, pred.data());
  test::GuardedBuffer gmax(g, "max", cap), gkey(g, "key", cap);
  ASSERT_TRUE(record_row_scores(g, rp, tp, gmax.view(), gkey.view(), tc).is_ok());
  auto c4 = to_ivec4(coarse, ccap), q4 = to_ivec4(query, qcap);
  std::vector<float> cs(ccap, 0.f);
  std::copy(coarse_score.begin(), coarse_score.end(), cs.begin());
  auto tcc = g.tensor("coarse coords", c4.size() * 4, vk::MemoryCategory::kState, c4.data());
  auto tcs = g.tensor("coarse score", cs.size() * 4, vk::MemoryCategory::kState, cs.data());
  auto tq = g.tensor("query", q4.size() * 4, vk::MemoryCategory::kState, q4.data());
  VoxelTable ct = table(g, ccap);
  ASSERT_TRUE(record_index_rows(g, tcc, ccap, ct, tc, 1, 3).is_ok());
  test::GuardedBuffer gq(g, "prune", qcap);
  ASSERT_TRUE(record_prune_scores(g, {qcap, 2, 32, ccap}, tq, ct, tcs, gq.view(), tc).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());
  auto gm = gmax.read(**graph), gk = gkey.read(**graph), gp = gq.read(**graph);
  gm.resize(rows);
  gk.resize(rows);
  gp.resize(query.size());
  EXPECT_PARITY(gm, want_max, 0.0, 0.0);
  EXPECT_PARITY(gk, want_key, 1e-12, 1e-6);  // exp() on the device vs libm
  EXPECT_PARITY(gp, want_prune, 0.0, 0.0);   // dyadic weights, same summation order: exact
  EXPECT_EQ(gp.back(), 0.f);                 // no coarse neighbour scores 0
  EXPECT_TRUE(gmax.guards_intact(**graph));
  EXPECT_TRUE(gq.guards_intact(**graph));
}

}  // namespace
}  // namespace ep::ops
