#include "embodied/nets/attention.h"

#include "embodied/ops/matmul.h"
#include "embodied/ops/softmax.h"

namespace ep::nets {

Status record_attention(vk::GraphBuilder& g, const AttentionShape& s, vk::View q, vk::View k, vk::View v,
                        vk::View key_mask, vk::View context) {
  if (!s.queries || !s.keys || !s.heads || !s.head_dim || s.keys % 4 || s.head_dim % 4) {
    return Status::error(StatusCode::kInvalidArgument, "attention: %u queries, %u keys (multiple of 4), %u heads of %u",
                         s.queries, s.keys, s.heads, s.head_dim);
  }
  ops::MatmulParams qk;  // scores[h] = Q_h K_h^T: W = K rows in [N][K] layout
  qk.m = s.queries, qk.k = s.head_dim, qk.n = s.keys, qk.batch = s.heads, qk.w_layout = ops::WeightLayout::kNK;
  qk.lda = s.ldq, qk.a_batch_stride = s.head_dim, qk.ldw = s.ldk, qk.w_batch_stride = s.head_dim;
  vk::View scores = g.tensor("attention scores", qk.o_floats() * 4, vk::MemoryCategory::kActivations);
  EP_RETURN_IF_ERROR(ops::record_matmul(g, qk, q, k, {}, {}, scores));
  ops::SoftmaxParams sm;
  sm.rows = s.heads * s.queries, sm.length = s.keys, sm.scale = s.scale, sm.mask = s.mask, sm.mask_rows = 1;
  EP_RETURN_IF_ERROR(ops::record_softmax(g, sm, scores, key_mask, scores));
  ops::MatmulParams pv;  // context[:, h] = P_h V_h: W = V rows in [K][N] layout
  pv.m = s.queries, pv.k = s.keys, pv.n = s.head_dim, pv.batch = s.heads, pv.w_layout = ops::WeightLayout::kKN;
  pv.a_batch_stride = uint64_t(s.queries) * s.keys, pv.ldw = s.ldv, pv.w_batch_stride = s.head_dim;
  pv.ldo = s.ldo, pv.o_batch_stride = s.head_dim;
  return ops::record_matmul(g, pv, scores, v, {}, {}, context);
}

}  // namespace ep::nets
