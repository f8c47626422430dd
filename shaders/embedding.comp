#version 450
// Token embeddings of a transformer's input (RoBERTa):
//   out[t] = (word[ids[t]] + type_row) + pos[pos_ids[t]]      (the reference's order of sums)
// One invocation per vec4 of the output. ids holds the token ids of rows 0..rows-1, then their
// position ids; ids outside a table read its row 0 (the host checks them before a run).
// FP16_WORDS (spec 0): the word table holds IEEE halves, 4 per uvec2. The word binding holds
// rows first..first + count - 1 of the table (a table beyond one binding takes a dispatch per
// chunk); an invocation writes only when its word row is in the chunk.
layout(local_size_x = 64) in;
layout(constant_id = 0) const uint FP16_WORDS = 0;

layout(std430, binding = 0) readonly buffer Ids { uint ids[]; };          // [rows] ids, [rows] position ids
layout(std430, binding = 1) readonly buffer Words { vec4 words[]; };      // [vocab][width / 4]
layout(std430, binding = 2) readonly buffer WordsH { uvec2 words_h[]; };  // the same as halves
layout(std430, binding = 3) readonly buffer Pos { vec4 pos[]; };          // [positions][width / 4]
layout(std430, binding = 4) readonly buffer Type { vec4 type_row[]; };    // [width / 4]
layout(std430, binding = 5) writeonly buffer O { vec4 o[]; };             // [rows][width / 4]
layout(push_constant) uniform Push {
  uint rows, w4, vocab, positions, first, count;
} p;

void main() {
  const uint i = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  if (i >= p.rows * p.w4) return;
  const uint t = i / p.w4, c = i - t * p.w4;
  uint id = ids[t], pid = ids[p.rows + t];
  if (id >= p.vocab) id = 0u;
  if (pid >= p.positions) pid = 0u;
  if (id < p.first || id - p.first >= p.count) return;  // another chunk's row
  const uint local = id - p.first;
  vec4 w;
  if (FP16_WORDS != 0u) {
    const uvec2 h = words_h[local * p.w4 + c];
    w = vec4(unpackHalf2x16(h.x), unpackHalf2x16(h.y));
  } else {
    w = words[local * p.w4 + c];
  }
  o[i] = (w + type_row[c]) + pos[pid * p.w4 + c];
}
