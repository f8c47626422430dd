// The ops of multi-head attention composed as the text encoder and the grounding decoder use
// them, heads read in place from packed [tokens][heads * head_dim] tensors:
//   scores[h] = Q_h K_h^T (matmul, W = K in [N][K] layout), probs = softmax(scores / sqrt(d) + key mask),
//   context[:, h] = probs[h] V_h (matmul, W = V in [K][N] layout), written into its head's columns.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "embodied/ops/matmul.h"
#include "embodied/ops/softmax.h"
#include "support/parity.h"
#include "support/vk_fixture.h"

namespace ep::ops {
namespace {

using test::GuardedBuffer;

class AttentionOps : public test::VkTest {};

TEST_F(AttentionOps, HeadsComposeFromStridedViews) {
  const uint32_t heads = 3, d = 8, width = heads * d, tokens = 12, valid = 9;  // 3 padded keys
  auto q = test::random_floats(tokens * width, 31, -1.f, 1.f);
  auto k = test::random_floats(tokens * width, 32, -1.f, 1.f);
  auto v = test::random_floats(tokens * width, 33, -1.f, 1.f);
  std::vector<float> mask(tokens, 0.f);
  for (uint32_t j = valid; j < tokens; ++j) mask[j] = -std::numeric_limits<float>::infinity();

  MatmulParams qk;  // [tokens][tokens] per head
  qk.m = tokens, qk.k = d, qk.n = tokens, qk.batch = heads, qk.w_layout = WeightLayout::kNK;
  qk.lda = width, qk.a_batch_stride = d, qk.ldw = width, qk.w_batch_stride = d;
  SoftmaxParams sm;
  sm.rows = heads * tokens, sm.length = tokens, sm.scale = 1.f / std::sqrt(float(d)), sm.mask = true, sm.mask_rows = 1;
  MatmulParams pv;  // context[:, h * d .. h * d + d)
  pv.m = tokens, pv.k = tokens, pv.n = d, pv.batch = heads, pv.w_layout = WeightLayout::kKN;
  pv.a_batch_stride = uint64_t(tokens) * tokens, pv.ldw = width, pv.w_batch_stride = d, pv.ldo = width, pv.o_batch_stride = d;

  vk::GraphBuilder g(test::device(), test::kernels());
  GuardedBuffer gq(g, "q", q.size(), q.data()), gk(g, "k", k.size(), k.data()), gv(g, "v", v.size(), v.data());
  GuardedBuffer gm(g, "mask", mask.size(), mask.data()), gs(g, "scores", qk.o_floats()), gc(g, "context", tokens * width);
  ASSERT_TRUE(record_matmul(g, qk, gq.view(), gk.view(), vk::View(), vk::View(), gs.view()).is_ok());
  ASSERT_TRUE(record_softmax(g, sm, gs.view(), gm.view(), gs.view()).is_ok());
  ASSERT_TRUE(record_matmul(g, pv, gs.view(), gv.view(), vk::View(), vk::View(), gc.view()).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  ASSERT_TRUE((*graph)->run(0).is_ok());

  // Reference straight from the definition, per head, in double.
  std::vector<float> want(tokens * width);
  for (uint32_t h = 0; h < heads; ++h) {
    for (uint32_t i = 0; i < tokens; ++i) {
      std::vector<double> s(tokens);
      double m = -1e300, sum = 0;
      for (uint32_t j = 0; j < valid; ++j) {
        double dot = 0;
        for (uint32_t c = 0; c < d; ++c) dot += double(q[i * width + h * d + c]) * k[j * width + h * d + c];
        s[j] = dot / std::sqrt(double(d));
        m = std::max(m, s[j]);
      }
      for (uint32_t j = 0; j < valid; ++j) sum += std::exp(s[j] - m);
      for (uint32_t c = 0; c < d; ++c) {
        double acc = 0;
        for (uint32_t j = 0; j < valid; ++j) acc += std::exp(s[j] - m) / sum * v[j * width + h * d + c];
        want[i * width + h * d + c] = float(acc);
      }
    }
  }
  // Tolerance: three fp32 stages over at most 12 terms each.
  EXPECT_PARITY(gc.read(**graph), want, 1e-11, 1e-5);
  EXPECT_TRUE(gc.guards_intact(**graph));
  EXPECT_TRUE(gs.guards_intact(**graph));
}

}  // namespace
}  // namespace ep::ops
