#version 450
// Scores of the FCAF3D head.
//   MODE 0: per predictor row, the max class logit (the next level's prune score) and the
//           nms_pre key sigmoid(max logit) * sigmoid(centerness)
//   MODE 1: per query row q (stride t), MinkowskiEngine's trilinear interpolation of the coarse
//           level's prune score (stride T = 2t): neighbours n = floor(q/T) T + T d, d in {0,1}^3
//           in the order bit 2 = x, bit 1 = y, bit 0 = z, weight prod(1 - |q - n| / T) (x, y, z
//           order), absent neighbours add 0, no renormalisation (the reference's float order).
#extension GL_GOOGLE_include_directive : require
#include "voxel_hash.glsl"

layout(local_size_x = 64) in;
layout(constant_id = 0) const uint MODE = 0;

layout(std430, binding = 0) readonly buffer Pred { float pred[]; };       // [rows][stride]: center, reg, cls
layout(std430, binding = 1) writeonly buffer MaxLogit { float max_logit[]; };
layout(std430, binding = 2) writeonly buffer NmsKey { float nms_key[]; };
layout(std430, binding = 3) readonly buffer QCoords { ivec4 q_coords[]; };
layout(std430, binding = 4) readonly buffer CKeys { uint64_t c_keys[]; };
layout(std430, binding = 5) readonly buffer CRows { uint c_rows[]; };
layout(std430, binding = 6) readonly buffer CScore { float c_score[]; };
layout(std430, binding = 7) writeonly buffer QScore { float q_score[]; };
layout(std430, binding = 8) readonly buffer Counts { uint counts[]; };
layout(push_constant) uniform Push {
  uint count, capacity;   // rows this mode runs over
  uint pred_stride;       // floats per predictor row
  uint cls_offset, classes;
  uint c_mask;            // coarse table slots - 1
  int coarse_stride;      // T
} p;

uint find_coarse(ivec3 c) {
  if (!coord_in_key_range(c)) return kNone;
  const uint64_t key = pack_key(c);
  uint s = hash_home(key, p.c_mask);
  for (uint probe = 0; probe < kMaxProbes; ++probe) {
    const uint64_t k = c_keys[s];
    if (k == key) return c_rows[s];
    if (k == kEmptyKey) return kNone;
    s = (s + 1u) & p.c_mask;
  }
  return kNone;
}

float sigmoid(float x) { return 1.0 / (1.0 + exp(-x)); }

void main() {
  const uint r = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  if (r >= min(counts[p.count], p.capacity)) return;
  if (MODE == 0) {
    const uint base = r * p.pred_stride;
    float m = pred[base + p.cls_offset];
    for (uint c = 1; c < p.classes; ++c) m = max(m, pred[base + p.cls_offset + c]);
    max_logit[r] = m;
    nms_key[r] = sigmoid(m) * sigmoid(pred[base]);
  } else {
    const ivec3 q = q_coords[r].xyz;
    const int T = p.coarse_stride;
    const ivec3 lower = floor_div3(q, T) * T;
    const vec3 qf = vec3(q);
    precise float s = 0.0;
    for (uint n = 0; n < 8; ++n) {
      const ivec3 d = ivec3(int((n >> 2) & 1u), int((n >> 1) & 1u), int(n & 1u));
      const ivec3 corner = lower + d * T;
      const uint row = find_coarse(corner);
      if (row == kNone) continue;
      precise float w = 1.0;
      w = w * (1.0 - abs(qf.x - float(corner.x)) / float(T));
      w = w * (1.0 - abs(qf.y - float(corner.y)) / float(T));
      w = w * (1.0 - abs(qf.z - float(corner.z)) / float(T));
      s = s + w * c_score[row];
    }
    q_score[r] = s;
  }
}
