#include "ops/embedding.h"

#include "ops/dispatch_grid.h"

namespace ep::ops {

Status validate(const EmbeddingParams& p) {
  if (!p.rows || !p.width || p.width % 4 || !p.vocab || !p.positions) {
    return Status::error(StatusCode::kInvalidArgument, "embedding: %u rows of width %u, vocab %u, positions %u", p.rows,
                         p.width, p.vocab, p.positions);
  }
  if (uint64_t(p.vocab) * p.width > 0xffffffffull || uint64_t(p.rows) * p.width > 0xffffffffull) {
    return Status(StatusCode::kOutOfRange, "embedding: table too large for 32-bit indexing");
  }
  return Status::ok();
}

Status record_embedding(vk::GraphBuilder& g, const EmbeddingParams& p, vk::View ids, vk::View words, vk::View positions,
                        vk::View type_row, vk::View out) {
  EP_RETURN_IF_ERROR(validate(p));
  const uint64_t row = uint64_t(p.width) * 4;
  const vk::Arg args[] = {vk::in(ids, uint64_t(p.rows) * 8),     vk::in(words, p.word_bytes()),
                          vk::in(words, p.word_bytes()),         vk::in(positions, row * p.positions),
                          vk::in(type_row, row),                 vk::out(out, row * p.rows)};
  const uint32_t push[4] = {p.rows, p.width / 4, p.vocab, p.positions};
  return g.dispatch("embedding", {p.fp16_words ? 1u : 0u}, args, push, sizeof(push), grid_1d(uint64_t(p.rows) * p.width / 4, 64));
}

void roberta_position_ids(const uint32_t* ids, uint32_t rows, uint32_t pad, uint32_t* out) {
  uint32_t seen = 0;
  for (uint32_t t = 0; t < rows; ++t) {
    if (ids[t] != pad) {
      ++seen;
      out[t] = seen + pad;
    } else {
      out[t] = pad;
    }
  }
}

void embedding_reference(const EmbeddingParams& p, const uint32_t* ids, const float* words, const float* positions,
                         const float* type_row, float* out) {
  for (uint32_t t = 0; t < p.rows; ++t) {
    uint32_t id = ids[t], pid = ids[p.rows + t];
    if (id >= p.vocab) id = 0;
    if (pid >= p.positions) pid = 0;
    for (uint32_t c = 0; c < p.width; ++c) {
      out[uint64_t(t) * p.width + c] =
          (words[uint64_t(id) * p.width + c] + type_row[c]) + positions[uint64_t(pid) * p.width + c];
    }
  }
}

}  // namespace ep::ops
