// Parity of the grounding pipeline's small ops with their CPU references: token embeddings
// (fp32 and fp16 word tables), the masked row maximum (contrastive scores), and the box /
// query steps of the decoder (voxel xyz, box decode, query mask).
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstring>
#include <limits>

#include "embodied/ops/embedding.h"
#include "embodied/ops/ground_boxes.h"
#include "embodied/ops/half.h"
#include "embodied/ops/row_max.h"
#include "support/parity.h"
#include "support/vk_fixture.h"

namespace ep::ops {
namespace {

using test::GuardedBuffer;
constexpr float kInf = std::numeric_limits<float>::infinity();

std::vector<float> as_floats(const std::vector<uint32_t>& u) {
  std::vector<float> f(u.size());
  for (size_t i = 0; i < u.size(); ++i) f[i] = std::bit_cast<float>(u[i]);
  return f;
}

// rows, width, fp16 word table, word rows per dispatch (0 = one binding's worth).
class EmbeddingParity : public test::VkTest,
                        public ::testing::WithParamInterface<std::tuple<uint32_t, uint32_t, bool, uint32_t>> {};

TEST_P(EmbeddingParity, MatchesReference) {
  const auto [rows, width, fp16, chunk_rows] = GetParam();
  EmbeddingParams p{rows, width, 50, 20, fp16, chunk_rows};
  auto words = test::random_floats(size_t(p.vocab) * width, 1, -1.f, 1.f);
  auto pos = test::random_floats(size_t(p.positions) * width, 2, -1.f, 1.f);
  auto type = test::random_floats(width, 3, -1.f, 1.f);
  std::vector<uint32_t> ids(2 * rows);
  const uint32_t real = rows > 2 ? rows - 2 : rows;  // the last two rows are padding (id 1)
  for (uint32_t t = 0; t < rows; ++t) ids[t] = t < real ? (t * 7 + 3) % p.vocab : 1;
  if (rows > 3) ids[1] = 77;  // out of the table: reads row 0
  roberta_position_ids(ids.data(), rows, 1, ids.data() + rows);
  std::vector<float> words_dev = words;
  if (fp16) {  // halves packed two per float slot; the reference reads the widened halves
    std::vector<uint16_t> h(words.size());
    floats_to_halves(words.data(), words.size(), h.data());
    words_dev.assign((words.size() + 1) / 2, 0.f);
    std::memcpy(words_dev.data(), h.data(), h.size() * 2);
    for (size_t i = 0; i < words.size(); ++i) words[i] = half_to_float(h[i]);
  }
  const auto idf = as_floats(ids);
  vk::GraphBuilder g(test::device(), test::kernels());
  GuardedBuffer gi(g, "ids", idf.size(), idf.data()), gw(g, "words", words_dev.size(), words_dev.data());
  GuardedBuffer gp(g, "pos", pos.size(), pos.data()), gt(g, "type", type.size(), type.data());
  GuardedBuffer go(g, "out", size_t(rows) * width);
  ASSERT_TRUE(record_embedding(g, p, gi.view(), gw.view(), gp.view(), gt.view(), go.view()).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());
  std::vector<float> want(size_t(rows) * width);
  embedding_reference(p, ids.data(), words.data(), pos.data(), type.data(), want.data());
  // Tolerance: the same two fp32 additions in the same order: exact.
  EXPECT_PARITY(go.read(**graph), want, 0.0, 0.0);
  EXPECT_TRUE(go.guards_intact(**graph));
}

INSTANTIATE_TEST_SUITE_P(Shapes, EmbeddingParity,
                         ::testing::Values(std::make_tuple(1u, 4u, false, 0u), std::make_tuple(11u, 96u, false, 0u),
                                           std::make_tuple(16u, 96u, true, 0u), std::make_tuple(37u, 12u, true, 0u),
                                           std::make_tuple(256u, 32u, false, 0u),
                                           // the table in chunks (as a 147 MiB table under a 128 MiB binding)
                                           std::make_tuple(37u, 96u, false, 16u), std::make_tuple(37u, 96u, true, 16u),
                                           std::make_tuple(256u, 32u, false, 7u)));

TEST(Embedding, PositionIdsCountRealTokensFromPadPlusOne) {
  const uint32_t ids[6] = {0, 5, 8, 2, 1, 1};
  uint32_t pos[6];
  roberta_position_ids(ids, 6, 1, pos);
  EXPECT_EQ(std::vector<uint32_t>(pos, pos + 6), (std::vector<uint32_t>{2, 3, 4, 5, 1, 1}));
}

struct RowMaxCase {
  uint32_t rows, length, stride;
  bool col, row;
};
class RowMaxParity : public test::VkTest, public ::testing::WithParamInterface<RowMaxCase> {};

TEST_P(RowMaxParity, MatchesReference) {
  const RowMaxCase c = GetParam();
  RowMaxParams p{c.rows, c.length, c.stride, 0.125f, -4.59512f, c.col, c.row};
  auto x = test::random_floats(size_t(c.rows - 1) * p.stride_or_default() + c.length, 4, -8.f, 8.f);
  std::vector<float> col(c.length, 0.f), row(c.rows, 0.f);
  for (uint32_t j = 0; j < c.length; ++j) col[j] = (j % 5 == 3) ? -kInf : 0.f;
  for (uint32_t r = 0; r < c.rows; ++r) row[r] = (r % 7 == 2) ? -kInf : 0.f;
  if (c.col && c.length > 2) col[c.length - 1] = -kInf;
  vk::GraphBuilder g(test::device(), test::kernels());
  GuardedBuffer gx(g, "x", x.size(), x.data()), gc(g, "col", col.size(), col.data()), gr(g, "row", row.size(), row.data());
  GuardedBuffer go(g, "out", c.rows);
  ASSERT_TRUE(record_row_max(g, p, gx.view(), gc.view(), gr.view(), go.view()).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());
  std::vector<float> want(c.rows);
  row_max_reference(p, x.data(), col.data(), row.data(), want.data());
  const auto got = go.read(**graph);
  // Exact: a maximum of the same fp32 terms, then one addition. -inf rows compared apart.
  std::vector<float> gf, wf;
  for (uint32_t r = 0; r < c.rows; ++r) {
    if (std::isinf(want[r])) {
      EXPECT_EQ(got[r], want[r]) << "row " << r;
    } else {
      gf.push_back(got[r]);
      wf.push_back(want[r]);
    }
  }
  EXPECT_PARITY(gf, wf, 0.0, 0.0);
  EXPECT_TRUE(go.guards_intact(**graph));
}

INSTANTIATE_TEST_SUITE_P(Shapes, RowMaxParity,
                         ::testing::Values(RowMaxCase{1, 1, 0, false, false}, RowMaxCase{256, 11, 16, true, true},
                                           RowMaxCase{300, 16, 0, true, false}, RowMaxCase{65, 7, 9, false, true},
                                           RowMaxCase{3367, 32, 32, true, true}));

class RowMaxEdge : public test::VkTest {};

TEST_F(RowMaxEdge, AllMaskedRowIsMinusInfinity) {
  RowMaxParams p{2, 3, 0, 1.f, 2.f, true, false};
  const float x[6] = {1, 2, 3, 4, 5, 6}, col[3] = {-kInf, -kInf, -kInf};
  vk::GraphBuilder g(test::device(), test::kernels());
  GuardedBuffer gx(g, "x", 6, x), gc(g, "col", 3, col), go(g, "out", 2);
  ASSERT_TRUE(record_row_max(g, p, gx.view(), gc.view(), {}, go.view()).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());
  const auto got = go.read(**graph);
  EXPECT_EQ(got[0], -kInf);
  EXPECT_EQ(got[1], -kInf);
}

class GroundBoxesParity : public test::VkTest {};

TEST_F(GroundBoxesParity, XyzDecodeAndQueryMask) {
  const uint32_t rows = 67, n_scores = 90, selected = 61;
  const float vs = 0.01f, min_size = 0.02f;
  std::vector<uint32_t> coords(rows * 4);
  for (uint32_t r = 0; r < rows; ++r) {
    for (int a = 0; a < 3; ++a) coords[r * 4 + a] = std::bit_cast<uint32_t>(int32_t(r * 37 % 501) * 8 - 1600 + a * 64);
    coords[r * 4 + 3] = 0;
  }
  auto delta = test::random_floats(size_t(rows) * kBoxRowFloats, 5, -2.f, 2.f);
  delta[3] = -9.f;  // exp below min_size: clamped
  auto scores = test::random_floats(n_scores, 6, -3.f, 3.f);
  for (uint32_t i = 0; i < n_scores; i += 9) scores[i] = -kInf;
  std::vector<uint32_t> source(rows), count_words(4, 0);
  for (uint32_t r = 0; r < rows; ++r) source[r] = (r * 13) % n_scores;
  count_words[2] = selected;
  const auto cf = as_floats(coords), sf = as_floats(source), kf = as_floats(count_words);

  vk::GraphBuilder g(test::device(), test::kernels());
  GuardedBuffer gc(g, "coords", cf.size(), cf.data()), gd(g, "delta", delta.size(), delta.data());
  GuardedBuffer gs(g, "source", sf.size(), sf.data()), gsc(g, "scores", scores.size(), scores.data());
  GuardedBuffer gk(g, "counts", kf.size(), kf.data());
  GuardedBuffer gx(g, "xyz", size_t(rows) * 4), gb(g, "boxes", size_t(rows) * kBoxRowFloats), gm(g, "mask", rows);
  ASSERT_TRUE(record_voxel_xyz(g, rows, vs, gc.view(), gx.view()).is_ok());
  ASSERT_TRUE(record_box_decode(g, rows, vs, min_size, gc.view(), gd.view(), gb.view()).is_ok());
  ASSERT_TRUE(record_query_mask(g, rows, gs.view(), gsc.view(), n_scores, gk.view(), 2, gm.view()).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());

  std::vector<float> want_xyz(size_t(rows) * 4, 0.f), want_box(size_t(rows) * kBoxRowFloats, 0.f), want_mask(rows);
  for (uint32_t r = 0; r < rows; ++r) {
    int32_t seed[3];
    for (int a = 0; a < 3; ++a) {
      seed[a] = std::bit_cast<int32_t>(coords[r * 4 + a]);
      want_xyz[r * 4 + a] = float(seed[a]) * vs;
    }
    box_decode_reference(vs, min_size, seed, &delta[size_t(r) * kBoxRowFloats], &want_box[size_t(r) * kBoxRowFloats]);
    want_mask[r] = (r < selected && scores[source[r]] != -kInf) ? 0.f : -kInf;
  }
  EXPECT_PARITY(gx.read(**graph), want_xyz, 0.0, 0.0);  // the same product
  // exp in GLSL is within a few ulp of libm's.
  EXPECT_PARITY(gb.read(**graph), want_box, 1e-12, 2e-6);
  EXPECT_EQ(gb.read(**graph)[3], min_size);
  const auto mask = gm.read(**graph);
  for (uint32_t r = 0; r < rows; ++r) EXPECT_EQ(mask[r], want_mask[r]) << "query " << r;
  EXPECT_TRUE(gx.guards_intact(**graph));
  EXPECT_TRUE(gb.guards_intact(**graph));
  EXPECT_TRUE(gm.guards_intact(**graph));
}

TEST_F(GroundBoxesParity, QueryOrderAndGatherRows) {
  const uint32_t rows = 45, n_scores = 70, selected = 40, words = 5;
  auto scores = test::random_floats(n_scores, 8, -3.f, 3.f);
  scores[3] = scores[10];  // a tie: the lower query first
  std::vector<uint32_t> source(rows), count_words(4, 0);
  for (uint32_t r = 0; r < rows; ++r) source[r] = (r * 11 + 3) % n_scores;
  source[7] = 3, source[20] = 10;
  count_words[1] = selected;
  auto in = test::random_floats(size_t(rows) * words, 9, -1.f, 1.f);
  const auto sf = as_floats(source), kf = as_floats(count_words);

  vk::GraphBuilder g(test::device(), test::kernels());
  GuardedBuffer gs(g, "source", sf.size(), sf.data()), gsc(g, "scores", scores.size(), scores.data());
  GuardedBuffer gk(g, "counts", kf.size(), kf.data()), gi(g, "in", in.size(), in.data());
  GuardedBuffer gp(g, "perm", rows), go(g, "out", size_t(rows) * words);
  ASSERT_TRUE(record_query_order(g, rows, gs.view(), gsc.view(), n_scores, gk.view(), 1, gp.view()).is_ok());
  ASSERT_TRUE(record_gather_rows(g, rows, words, gp.view(), gi.view(), rows, go.view()).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());

  std::vector<uint32_t> perm(rows);
  query_order_reference(rows, selected, source.data(), scores.data(), perm.data());
  const auto got_perm = gp.read(**graph);
  for (uint32_t r = 0; r < rows; ++r) EXPECT_EQ(std::bit_cast<uint32_t>(got_perm[r]), perm[r]) << "rank " << r;
  std::vector<float> want(size_t(rows) * words);
  for (uint32_t r = 0; r < rows; ++r) {
    for (uint32_t w = 0; w < words; ++w) want[size_t(r) * words + w] = in[size_t(perm[r]) * words + w];
  }
  EXPECT_PARITY(go.read(**graph), want, 0.0, 0.0);  // a copy: bit exact
  EXPECT_TRUE(gp.guards_intact(**graph));
  EXPECT_TRUE(go.guards_intact(**graph));
}

}  // namespace
}  // namespace ep::ops
