#version 450
// One point-to-plane ICP step's sums (see runtime/ops/icp_reduce.h): each workgroup takes a
// band of rows of the level, each invocation every 128th pixel of each row (no division for
// the pixel's coordinates); it associates each with the model pixel it projects to and
// accumulates the terms in registers; the workgroup then adds its 128 partials in shared
// memory and writes one row of 32 sums. Association and gates use multiplies and adds
// only, under `precise`, so they match the CPU reference bit for bit.
#extension GL_EXT_control_flow_attributes : require
layout(local_size_x = 128) in;

layout(std430, binding = 0) readonly buffer Camera {
  uint width, height;
  float inv_shift, min_depth, max_depth;
  float space, depth;
  float downsample_abs, downsample_rel;
  float jump_rel;
  float fx, fy, cx, cy;
  uint reserved0, reserved1;
} cam;
layout(std430, binding = 1) readonly buffer Step {
  vec4 rt[3];  // rows of [R | t], source -> model camera
  float max_distance2, min_normal_cos, huber;
  float inv_fx0, inv_fy0;
  uint reserved[3];
} st;
layout(std430, binding = 2) readonly buffer SourceDepth { float source_depth[]; };
layout(std430, binding = 3) readonly buffer SourceNormals { vec4 source_normals[]; };
layout(std430, binding = 4) readonly buffer ModelDepth { float model_depth[]; };
layout(std430, binding = 5) readonly buffer ModelNormals { vec4 model_normals[]; };
layout(std430, binding = 6) writeonly buffer Partials { float partials[]; };

layout(push_constant) uniform Push {
  uint level;        // the source's
  uint model_level;  // the model's: the same or coarser
  uint rows_per_group;
} pc;

const uint SUMS = 32u;
shared float group_sums[128][SUMS];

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

void main() {
  const float s = exp2(float(pc.level)), sm = exp2(float(pc.model_level));
  const uint w = cam.width >> pc.level, h = cam.height >> pc.level;
  const uint wm = cam.width >> pc.model_level, hm = cam.height >> pc.model_level;
  precise float cx = (cam.cx + 0.5) / s - 0.5;
  precise float cy = (cam.cy + 0.5) / s - 0.5;
  const float inv_fx = st.inv_fx0 * s, inv_fy = st.inv_fy0 * s;
  const float fxm = cam.fx / sm, fym = cam.fy / sm;
  precise float cxm = (cam.cx + 0.5) / sm - 0.5;
  precise float cym = (cam.cy + 0.5) / sm - 0.5;
  const float inv_fxm = st.inv_fx0 * sm, inv_fym = st.inv_fy0 * sm;
  // Unrolled loops: constant indices keep the 32 sums in registers.
  float acc[SUMS];
  [[unroll]] for (uint k = 0u; k < SUMS; ++k) acc[k] = 0.0;
  const uint v0 = gl_WorkGroupID.x * pc.rows_per_group, v1 = min(v0 + pc.rows_per_group, h);
  for (uint v = v0; v < v1; ++v)
  for (uint u = gl_LocalInvocationID.x; u < w; u += 128u) {
    const uint i = v * w + u;
    const float z = source_depth[i];
    const vec4 ns = source_normals[i];
    if (!(z > 0.0) || ns.w != 1.0) continue;
    acc[30] += 1.0;
    precise vec3 p = vec3((float(u) - cx) * z * inv_fx, (float(v) - cy) * z * inv_fy, z);
    precise vec3 q;
    for (int r = 0; r < 3; ++r) q[r] = ((st.rt[r].x * p.x + st.rt[r].y * p.y) + st.rt[r].z * p.z) + st.rt[r].w;
    if (!(q.z > 0.0)) continue;
    const float fu = nearest(fxm, cxm, q.x, q.z), fv = nearest(fym, cym, q.y, q.z);
    if (!(fu >= 0.0 && fv >= 0.0 && fu < float(wm) && fv < float(hm))) continue;
    const uint j = uint(fv) * wm + uint(fu);
    const float zm = model_depth[j];
    const vec4 nm = model_normals[j];
    if (!(zm > 0.0) || nm.w != 1.0) continue;
    precise vec3 m = vec3((fu - cxm) * zm * inv_fxm, (fv - cym) * zm * inv_fym, zm);
    precise vec3 d = q - m;
    precise float d2 = (d.x * d.x + d.y * d.y) + d.z * d.z;
    if (d2 > st.max_distance2) continue;
    precise vec3 nr;
    for (int r = 0; r < 3; ++r) nr[r] = (st.rt[r].x * ns.x + st.rt[r].y * ns.y) + st.rt[r].z * ns.z;
    precise float cosine = (nm.x * nr.x + nm.y * nr.y) + nm.z * nr.z;
    if (cosine < st.min_normal_cos) continue;
    const float res = dot(nm.xyz, d);
    const float wt = abs(res) <= st.huber ? 1.0 : st.huber / abs(res);
    const vec3 qxn = cross(q, nm.xyz);
    const float jac[6] = float[6](qxn.x, qxn.y, qxn.z, nm.x, nm.y, nm.z);
    [[unroll]] for (int a = 0; a < 6; ++a) {
      const float wa = wt * jac[a];
      [[unroll]] for (int b = a; b < 6; ++b) acc[a * 6 - (a * (a - 1)) / 2 + (b - a)] += wa * jac[b];
      acc[21 + a] += wa * res;
    }
    acc[27] += wt * res * res;
    acc[28] += 1.0;
    acc[29] += res * res;
  }
  const uint t = gl_LocalInvocationID.x;
  [[unroll]] for (uint k = 0u; k < SUMS; ++k) group_sums[t][k] = acc[k];
  barrier();
  for (uint half_size = 64u; half_size > 0u; half_size >>= 1) {
    if (t < half_size)
      [[unroll]] for (uint k = 0u; k < SUMS; ++k) group_sums[t][k] += group_sums[t + half_size][k];
    barrier();
  }
  if (t < SUMS) partials[gl_WorkGroupID.x * SUMS + t] = group_sums[0][t];
}
