#include "embodied/ops/embedding.h"

#include <algorithm>
#include <numeric>

#include "embodied/ops/dispatch_grid.h"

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
  // Chunks of whole word rows under the binding limit, each starting at an aligned offset.
  const vk::DeviceLimits& lim = g.context().limits();
  const uint64_t word_row = p.word_row_bytes();
  const uint64_t align = std::max<uint64_t>(lim.min_storage_offset_alignment, 4);
  const uint64_t row_step = align / std::gcd(align, word_row);  // rows per aligned offset step
  uint64_t chunk = p.chunk_rows ? p.chunk_rows : lim.max_storage_buffer_range / word_row;
  if (chunk < p.vocab) chunk -= chunk % row_step;
  if (chunk == 0) return Status(StatusCode::kUnsupported, "embedding: one aligned run of word rows exceeds a binding");
  chunk = std::min<uint64_t>(chunk, p.vocab);
  if (words.offset % align) return Status(StatusCode::kInvalidArgument, "embedding: word table offset not aligned");
  for (uint64_t first = 0; first < p.vocab; first += chunk) {
    const uint64_t n = std::min<uint64_t>(chunk, p.vocab - first);
    vk::View w = words;
    w.offset += first * word_row;
    const vk::Arg args[] = {vk::in(ids, uint64_t(p.rows) * 8),     vk::in(w, n * word_row),
                            vk::in(w, n * word_row),               vk::in(positions, row * p.positions),
                            vk::in(type_row, row),                 vk::out(out, row * p.rows)};
    const uint32_t push[6] = {p.rows, p.width / 4, p.vocab, p.positions, uint32_t(first), uint32_t(n)};
    EP_RETURN_IF_ERROR(g.dispatch("embedding", {p.fp16_words ? 1u : 0u}, args, push, sizeof(push),
                                  grid_1d(uint64_t(p.rows) * p.width / 4, 64)));
  }
  return Status::ok();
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
