// The core of multi-head attention on packed row-major tensors, each head read in place from
// its columns (the layout of nn.MultiheadAttention and of RoBERTa's self-attention):
//   context[:, h*d .. h*d + d) = softmax(Q_h K_h^T * scale + key_mask) V_h
// Q, K and V are [rows][ld] float views whose head h occupies columns h*d .. h*d + d. The
// scores ([heads][queries][keys]) are an activation of the call. key_mask is additive (0 or
// -inf per key), shared by every query and head.
#pragma once

#include <cstdint>

#include "embodied/core/status.h"
#include "embodied/vk/graph.h"

namespace ep::nets {

struct AttentionShape {
  uint32_t queries = 0, keys = 0, heads = 0, head_dim = 0;
  uint32_t ldq = 0, ldk = 0, ldv = 0, ldo = 0;  // row strides in floats
  float scale = 1.f;                            // 1 / sqrt(head_dim) for both users
  bool mask = true;
};

Status record_attention(vk::GraphBuilder& g, const AttentionShape& s, vk::View q, vk::View k, vk::View v,
                        vk::View key_mask, vk::View context);

}  // namespace ep::nets
