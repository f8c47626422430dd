// Token embeddings (RoBERTa's input): out[t] = (word[id_t] + type) + position[pid_t] for rows
// t = 0..rows-1, rows of `width` floats (a multiple of 4). The ids and position ids come from a
// tensor written per prompt ([rows] ids then [rows] position ids, uint32); the word table may be
// stored as IEEE halves. A word table larger than one binding (RoBERTa's 50265 x 768 floats are
// 147 MiB, lavapipe binds 128 MiB) is read in chunks of whole rows, one dispatch per chunk, each
// writing the rows whose ids fall in it. The LayerNorm that follows is ops/layer_norm.
#pragma once

#include <cstdint>

#include "embodied/core/status.h"
#include "embodied/vk/graph.h"

namespace ep::ops {

struct EmbeddingParams {
  uint32_t rows = 0;
  uint32_t width = 0;
  uint32_t vocab = 0;      // rows of the word table
  uint32_t positions = 0;  // rows of the position table
  bool fp16_words = false;
  uint32_t chunk_rows = 0;  // word-table rows per dispatch; 0 = as many as one binding holds
  uint64_t word_row_bytes() const { return uint64_t(width) * (fp16_words ? 2 : 4); }
  uint64_t word_bytes() const { return uint64_t(vocab) * word_row_bytes(); }
};

Status validate(const EmbeddingParams& p);

// `type_row` is one row of `width` floats (token type 0).
Status record_embedding(vk::GraphBuilder& g, const EmbeddingParams& p, vk::View ids, vk::View words, vk::View positions,
                        vk::View type_row, vk::View out);

// RoBERTa's position ids for one unpadded prompt of `count` tokens followed by padding up to
// `rows`: real tokens get pad + 1, pad + 2, ...; padding gets pad (create_position_ids_from_input_ids).
void roberta_position_ids(const uint32_t* ids, uint32_t rows, uint32_t pad, uint32_t* out);

// `words` as floats (halves already widened when fp16_words).
void embedding_reference(const EmbeddingParams& p, const uint32_t* ids, const float* words, const float* positions,
                         const float* type_row, float* out);

}  // namespace ep::ops
