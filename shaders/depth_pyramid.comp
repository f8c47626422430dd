#version 450
// The odometry's depth pyramid (see runtime/ops/depth_pyramid.h), one variant per STAGE:
//   0 convert     raw uint16 -> metres and their bilateral mean over a (2 RADIUS + 1)^2 window
//   1 downsample  level l -> l + 1: the mean of the 2x2 block's values near its minimum
//   2 normals     level l: central-difference normals facing the camera
// One invocation per output pixel of the frame's level (the grid covers the capacity).
#ifndef STAGE
#define STAGE 0
#endif
layout(local_size_x = 64) in;
layout(constant_id = 0) const int RADIUS = 2;

layout(std430, binding = STAGE == 0 ? 1 : 0) readonly buffer Camera {
  uint width, height;
  float inv_shift, min_depth, max_depth;
  float space, depth;
  float downsample_abs, downsample_rel;
  float jump_rel;
  float fx, fy, cx, cy;
  uint reserved0, reserved1;
} cam;

#if STAGE == 0
layout(std430, binding = 0) readonly buffer Raw { uint raw_words[]; };
layout(std430, binding = 2) writeonly buffer Metres { float metres[]; };
layout(std430, binding = 3) writeonly buffer Filtered { float filtered[]; };
#elif STAGE == 1
layout(std430, binding = 1) readonly buffer In { float src[]; };
layout(std430, binding = 2) writeonly buffer Out { float dst[]; };
#else
layout(std430, binding = 1) readonly buffer Depth { float depth[]; };
layout(std430, binding = 2) writeonly buffer Normals { vec4 normals[]; };
#endif

layout(push_constant) uniform Push {
  uint level;
  uint pixel_capacity;
} pc;

uint item() { return gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x; }

#if STAGE == 0
float to_metres(uint i) {
  const uint raw = (raw_words[i >> 1] >> ((i & 1u) * 16u)) & 0xFFFFu;
  const float d = float(raw) * cam.inv_shift;
  return raw != 0u && d >= cam.min_depth && d <= cam.max_depth ? d : 0.0;
}

void main() {
  const uint w = cam.width, h = cam.height;
  const uint i = item();
  if (i >= min(w * h, pc.pixel_capacity)) return;
  const int u = int(i % w), v = int(i / w);
  const float d = to_metres(i);
  metres[i] = d;
  if (d == 0.0) {
    filtered[i] = 0.0;
    return;
  }
  float sum = 0.0, weights = 0.0;
  for (int dv = -RADIUS; dv <= RADIUS; ++dv) {
    for (int du = -RADIUS; du <= RADIUS; ++du) {
      const int x = u + du, y = v + dv;
      if (x < 0 || y < 0 || x >= int(w) || y >= int(h)) continue;
      const float q = to_metres(uint(y) * w + uint(x));
      if (q == 0.0) continue;
      const float dz = q - d;
      const float wt = exp(-float(du * du + dv * dv) * cam.space - dz * dz * cam.depth);
      sum += wt * q;
      weights += wt;
    }
  }
  filtered[i] = sum / weights;
}
#elif STAGE == 1
void main() {
  const uint wi = cam.width >> pc.level, wo = cam.width >> (pc.level + 1u), ho = cam.height >> (pc.level + 1u);
  const uint i = item();
  if (i >= min(wo * ho, pc.pixel_capacity)) return;
  const uint u = i % wo, v = i / wo;
  const uint base = 2u * v * wi + 2u * u;
  const float s[4] = float[4](src[base], src[base + 1u], src[base + wi], src[base + wi + 1u]);
  float m = 0.0;
  for (int k = 0; k < 4; ++k)
    if (s[k] > 0.0 && (m == 0.0 || s[k] < m)) m = s[k];
  float sum = 0.0, n = 0.0;
  if (m > 0.0) {
    const float limit = m + (cam.downsample_abs + cam.downsample_rel * m);
    for (int k = 0; k < 4; ++k)
      if (s[k] > 0.0 && s[k] <= limit) {
        sum += s[k];
        n += 1.0;
      }
  }
  dst[i] = n > 0.0 ? sum / n : 0.0;
}
#else
float fx_l, fy_l, cx_l, cy_l;

vec3 point(int u, int v, float z) { return vec3((float(u) - cx_l) * z / fx_l, (float(v) - cy_l) * z / fy_l, z); }

void main() {
  const uint w = cam.width >> pc.level, h = cam.height >> pc.level;
  const uint i = item();
  if (i >= min(w * h, pc.pixel_capacity)) return;
  const float s = exp2(-float(pc.level));
  fx_l = cam.fx * s;
  fy_l = cam.fy * s;
  cx_l = (cam.cx + 0.5) * s - 0.5;
  cy_l = (cam.cy + 0.5) * s - 0.5;
  const int u = int(i % w), v = int(i / w);
  normals[i] = vec4(0.0);
  if (u == 0 || v == 0 || u == int(w) - 1 || v == int(h) - 1) return;
  const float z = depth[i];
  const float l = depth[i - 1u], r = depth[i + 1u], t = depth[i - w], b = depth[i + w];
  if (z == 0.0 || l == 0.0 || r == 0.0 || t == 0.0 || b == 0.0) return;
  const float jump = cam.jump_rel * z;
  if (abs(l - z) > jump || abs(r - z) > jump || abs(t - z) > jump || abs(b - z) > jump) return;
  const vec3 dx = point(u + 1, v, r) - point(u - 1, v, l);
  const vec3 dy = point(u, v + 1, b) - point(u, v - 1, t);
  const vec3 c = cross(dy, dx);
  const float len = length(c);
  if (!(len > 0.0)) return;
  float k = 1.0 / len;
  if (dot(c, point(u, v, z)) > 0.0) k = -k;
  normals[i] = vec4(c * k, 1.0);
}
#endif
