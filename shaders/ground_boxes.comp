#version 450
// Grounding boxes and query bookkeeping, one invocation per row:
//   MODE 0 (xyz):    out[r] = (coords[r].xyz * voxel_size, 0): a voxel's min corner in metres;
//   MODE 1 (decode): the baseline box coder from the seed voxel's min corner s and the 9
//                    regression values d of the row (rows of 12 floats, 3 unused):
//                    centre = d[0:3] + s, size = max(exp(d[3:6]), min_size), Euler = d[6:9];
//                    the box row is (centre, size, Euler, 0, 0, 0);
//   MODE 2 (mask):   query q's additive mask: 0 when q < counts[count_index] and the score of its
//                    source row is above -inf, else -inf;
//   MODE 3 (rank):   the order of the selected queries by descending score of their source row,
//                    ties to the lower row (the official top-k order): perm[rank(q)] = q for
//                    q < counts[count_index], perm[q] = q beyond;
//   MODE 4 (gather): rows of `words` 32-bit words, out[r] = in[perm[r]] (bit exact).
layout(local_size_x = 64) in;
layout(constant_id = 0) const uint MODE = 0;

layout(std430, binding = 0) readonly buffer Coords { ivec4 coords[]; };
layout(std430, binding = 1) readonly buffer Delta { vec4 delta[]; };
layout(std430, binding = 2) writeonly buffer Out { vec4 o[]; };
layout(std430, binding = 3) readonly buffer Source { uint source[]; };
layout(std430, binding = 4) readonly buffer Score { float score[]; };
layout(std430, binding = 5) writeonly buffer Mask { float mask[]; };
layout(std430, binding = 6) readonly buffer Counts { uint counts[]; };
layout(std430, binding = 7) readonly buffer WordsIn { uint w_in[]; };
layout(std430, binding = 8) writeonly buffer WordsOut { uint w_out[]; };
layout(push_constant) uniform Push {
  uint rows, count_index;
  float voxel_size, min_size;
  uint words;
} p;

void main() {
  const uint r = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  if (MODE == 4u) {
    if (r >= p.rows * p.words) return;
    const uint row = r / p.words;
    w_out[r] = w_in[source[row] * p.words + (r - row * p.words)];
    return;
  }
  if (r >= p.rows) return;
  const float neg_inf = uintBitsToFloat(0xff800000u);
  if (MODE == 0u) {
    o[r] = vec4(vec3(coords[r].xyz) * p.voxel_size, 0.0);
  } else if (MODE == 1u) {
    const vec3 s = vec3(coords[r].xyz) * p.voxel_size;
    const vec4 d0 = delta[r * 3u], d1 = delta[r * 3u + 1u], d2 = delta[r * 3u + 2u];
    const vec3 size = max(exp(vec3(d0.w, d1.x, d1.y)), vec3(p.min_size));
    o[r * 3u] = vec4(d0.xyz + s, size.x);
    o[r * 3u + 1u] = vec4(size.y, size.z, d1.z, d1.w);
    o[r * 3u + 2u] = vec4(d2.x, 0.0, 0.0, 0.0);
  } else if (MODE == 2u) {
    const bool valid = r < counts[p.count_index] && score[source[r]] != neg_inf;
    mask[r] = valid ? 0.0 : neg_inf;
  } else {
    const uint n = min(counts[p.count_index], p.rows);
    if (r >= n) {
      w_out[r] = r;
      return;
    }
    const float s = score[source[r]];
    uint rank = 0u;
    for (uint j = 0u; j < n; ++j) {
      const float t = score[source[j]];
      rank += (t > s || (t == s && j < r)) ? 1u : 0u;
    }
    w_out[rank] = r;
  }
}
