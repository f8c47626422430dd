#version 450
// The odometry's rolling TSDF volume (see runtime/ops/tsdf_volume.h), one variant per STAGE:
//   0 mark       per sampled pixel: the blocks at d - trunc, d, d + trunc claim their slots
//   1 check      per sampled pixel: count the blocks that lost their slot to another block
//   2 integrate  one workgroup per listed block: project each voxel, fuse the frame's depth
//   3 raycast    per pixel of a level: the fused surface near the frame's own measurement
// Decisions use multiplies and adds only, under `precise`.
#ifndef STAGE
#define STAGE 0
#endif
#if STAGE == 2
layout(local_size_x = 8, local_size_y = 8) in;
#else
layout(local_size_x = 64) in;
#endif

layout(std430, binding = 0) readonly buffer Camera {
  uint width, height;
  float inv_shift, min_depth, max_depth;
  float space, depth;
  float downsample_abs, downsample_rel;
  float jump_rel;
  float fx, fy, cx, cy;
  uint reserved0, reserved1;
} cam;
layout(std430, binding = 1) readonly buffer Frame {
  vec4 c2w[3];  // rows of [R | t], camera -> world
  vec4 w2c[3];
  float voxel, inv_voxel, trunc, inv_trunc;
  float max_depth, unused, inv_fx, inv_fy;
  float inv_scale;
  uint frame, blocks, max_weight, samples;
  uint reserved[3];
  float reciprocal[];
} fr;
layout(std430, binding = 2) readonly buffer Metres { float metres[]; };
#if STAGE == 0
layout(std430, binding = 3) buffer Tags { ivec4 tags[]; };
layout(std430, binding = 4) writeonly buffer List { uint list[]; };
layout(std430, binding = 5) buffer Counts { uint counts[]; };
#elif STAGE == 1
layout(std430, binding = 3) readonly buffer Tags { ivec4 tags[]; };
layout(std430, binding = 4) buffer Counts { uint counts[]; };
#elif STAGE == 2
layout(std430, binding = 3) readonly buffer Tags { ivec4 tags[]; };
layout(std430, binding = 4) readonly buffer List { uint list[]; };
layout(std430, binding = 5) buffer Voxels { uint voxels[]; };
#else
layout(std430, binding = 3) readonly buffer Tags { ivec4 tags[]; };
layout(std430, binding = 4) readonly buffer Voxels { uint voxels[]; };
layout(std430, binding = 5) writeonly buffer Model { float model[]; };
#endif

layout(push_constant) uniform Push {
  uint stride;   // mark / check: every stride-th pixel
  uint items;    // invocations that do work (the capacity's sampled pixels, or its pixels)
  uint level;    // raycast: the pyramid level of the seed depth and of the model written
} pc;

uint item() { return gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x; }

// blocks is a power of two: b & (blocks - 1) is b mod blocks, negative b included.
uint slot_of(ivec3 b) {
  const int n = int(fr.blocks);
  const ivec3 m = b & (n - 1);
  return uint((m.x * n + m.y) * n + m.z);
}

vec3 transform(vec4 m[3], vec3 p) {
  precise vec3 q;
  for (int r = 0; r < 3; ++r) q[r] = ((m[r].x * p.x + m[r].y * p.y) + m[r].z * p.z) + m[r].w;
  return q;
}

#if STAGE == 0 || STAGE == 1
ivec3 block_at(uint u, uint v, float z) {
  precise vec3 p = vec3((float(u) - cam.cx) * z * fr.inv_fx, (float(v) - cam.cy) * z * fr.inv_fy, z);
  precise vec3 g = transform(fr.c2w, p) * fr.inv_voxel * 0.125;
  return ivec3(floor(g));
}

void main() {
  const uint w = cam.width, h = cam.height, s = pc.stride;
  const uint ws = (w + s - 1u) / s, hs = (h + s - 1u) / s;
  const uint i = item();
  if (i >= min(ws * hs, pc.items)) return;
  const uint u = (i % ws) * s, v = (i / ws) * s;
  const float d = metres[v * w + u];
  if (!(d > 0.0 && d <= fr.max_depth)) return;
  for (int k = -1; k <= 1; ++k) {
    precise float z = d + float(k) * fr.trunc;
    const ivec3 b = block_at(u, v, z);
    const uint slot = slot_of(b);
#if STAGE == 0
    const uint prev = uint(atomicMax(tags[slot].w, int(fr.frame)));
    if (prev < fr.frame) {  // the frame's first claim of this slot
      const bool clear = prev == 0u || tags[slot].xyz != b;
      tags[slot].xyz = b;
      list[atomicAdd(counts[0], 1u)] = slot | (clear ? 0x80000000u : 0u);
    }
#else
    if (tags[slot].xyz != b) atomicAdd(counts[1], 1u);
#endif
  }
}
#endif

// The pixel whose centre is nearest to f qa / qz + c, settled by multiplications.
float nearest(float f, float c, float qa, float qz) {
  precise float m = floor(f * qa / qz + c + 0.5);
  for (int k = 0; k < 2; ++k) {
    precise float e = f * qa - (m - c) * qz;
    if (e >= 0.5 * qz) m += 1.0;
    else if (e < -0.5 * qz) m -= 1.0;
  }
  return m;
}

float tsdf_value(uint word) { return float(int(word << 16) >> 16) * fr.inv_scale; }

#if STAGE == 2
void main() {
  const uint entry = list[gl_WorkGroupID.x + gl_WorkGroupID.y * gl_NumWorkGroups.x];
  const uint slot = entry & 0x7FFFFFFFu;
  const bool clear = (entry >> 31) != 0u;
  const ivec3 b = tags[slot].xyz;
  const uint w = cam.width, h = cam.height;
  for (uint z = 0u; z < 8u; ++z) {
    const uvec3 l = uvec3(gl_LocalInvocationID.xy, z);
    const uint index = slot * 512u + (l.z * 8u + l.y) * 8u + l.x;
    const uint old = clear ? 0u : voxels[index];
    uint word = old;
    precise vec3 p = (vec3(b * 8 + ivec3(l)) + 0.5) * fr.voxel;
    precise vec3 q = transform(fr.w2c, p);
    if (q.z > 0.0) {
      const float fu = nearest(cam.fx, cam.cx, q.x, q.z), fv = nearest(cam.fy, cam.cy, q.y, q.z);
      if (fu >= 0.0 && fv >= 0.0 && fu < float(w) && fv < float(h)) {
        const float d = metres[uint(fv) * w + uint(fu)];
        precise float diff = d - q.z;
        if (d > 0.0 && d <= fr.max_depth && diff >= -fr.trunc) {
          const uint wt = old >> 16;
          precise float f = min(1.0, diff * fr.inv_trunc);
          precise float t = (tsdf_value(old) * float(wt) + f) * fr.reciprocal[wt];
          const int ti = clamp(int(roundEven(t * 32767.0)), -32767, 32767);
          word = (min(wt + 1u, fr.max_weight) << 16) | (uint(ti) & 0xFFFFu);
        }
      }
    }
    voxels[index] = word;
  }
}
#endif

#if STAGE == 3
uint voxel_word(ivec3 vc, out bool held) {
  const ivec3 b = vc >> 3;
  const uint slot = slot_of(b);
  const ivec4 tag = tags[slot];
  held = tag.w != 0 && tag.xyz == b;
  const ivec3 l = vc & 7;
  return held ? voxels[slot * 512u + uint((l.z * 8 + l.y) * 8 + l.x)] : 0u;
}

// The trilinear tsdf at world point p over the corner voxels that hold a value (held by their
// slot, weight > 0), renormalised; false when those carry under half the interpolation weight
// (next to depth edges some voxels were never seen).
bool sample_at(vec3 p, out float value) {
  precise vec3 g = p * fr.inv_voxel - 0.5;
  const vec3 g0 = floor(g);
  precise vec3 t = g - g0;
  const ivec3 i0 = ivec3(g0);
  // The 8 corners are in one block unless i0 is on a block's last layer: one tag then.
  const bool one_block = all(lessThan(i0 & 7, ivec3(7)));
  uint base = 0u;
  if (one_block) {
    const ivec3 b = i0 >> 3;
    const uint slot = slot_of(b);
    const ivec4 tag = tags[slot];
    if (tag.w == 0 || tag.xyz != b) return false;
    const ivec3 l = i0 & 7;
    base = slot * 512u + uint((l.z * 8 + l.y) * 8 + l.x);
  }
  precise float sum = 0.0, held = 0.0;
  for (int c = 0; c < 8; ++c) {
    const ivec3 o = ivec3(c & 1, (c >> 1) & 1, c >> 2);
    bool in_slot = true;
    const uint word = one_block ? voxels[base + uint((o.z * 8 + o.y) * 8 + o.x)] : voxel_word(i0 + o, in_slot);
    if (!in_slot || (word >> 16) == 0u) continue;
    precise float wgt = ((o.x == 1 ? t.x : 1.0 - t.x) * (o.y == 1 ? t.y : 1.0 - t.y)) * (o.z == 1 ? t.z : 1.0 - t.z);
    sum += wgt * tsdf_value(word);
    held += wgt;
  }
  if (!(held >= 0.5)) return false;
  value = sum / held;
  return true;
}

void main() {
  const uint w = cam.width >> pc.level, h = cam.height >> pc.level;
  const uint i = item();
  if (i >= min(w * h, pc.items)) return;
  const uint u = i % w, v = i / w;
  const float s = exp2(float(pc.level));
  precise float cx = (cam.cx + 0.5) / s - 0.5;
  precise float cy = (cam.cy + 0.5) / s - 0.5;
  const float d = metres[i];
  float result = 0.0;
  if (d > 0.0 && d <= fr.max_depth) {
    precise vec3 ray = vec3((float(u) - cx) * (fr.inv_fx * s), (float(v) - cy) * (fr.inv_fy * s), 1.0);
    // From the measurement, steps of tsdf x trunc (the fused z-distance to the surface) and half a
    // voxel more, until two samples bracket the zero.
    precise float za = d;
    float fa;
    bool ok = sample_at(transform(fr.c2w, ray * za), fa);
    precise float zb = za;
    float fb = fa;
    for (uint k = 1u; ok && k < fr.samples; ++k) {
      // Half a voxel past the estimate, so that a linear tsdf is bracketed, not approached.
      precise float zn = clamp(zb + fb * fr.trunc + (fb > 0.0 ? 0.5 : -0.5) * fr.voxel, d - fr.trunc, d + fr.trunc);
      za = zb;
      fa = fb;
      zb = zn;
      ok = sample_at(transform(fr.c2w, ray * zb), fb);
      if (ok && (fa > 0.0) != (fb > 0.0)) break;
    }
    // A front face: positive on the camera's side of the crossing.
    if (ok && (fa > 0.0) != (fb > 0.0) && ((za < zb) == (fa > 0.0)))
      result = za + (zb - za) * (fa / (fa - fb));
  }
  model[i] = result;
}
#endif
