#!/usr/bin/env bash
# Proves the op parity tests can fail: applies one deliberate bug at a time to a shader,
# rebuilds, runs that op's tests, and expects them to fail; the shader is restored afterwards.
#   tools/check_tests_catch_broken_shaders.sh [build-dir] [shader-substring]
# With a shader substring (say conv2d) only the mutations of matching shaders run.
set -uo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
only=${2:-}
# shader | sed expression (the bug) | gtest filter
mutations=(
  "shaders/elementwise.comp|s/if (OP == 1) x += b\[i\];/if (OP == 1) x -= b[i];/|*Elementwise*"
  "shaders/elementwise.comp|s/o\[i\] = ep_activate4(x, ACT);/o[i + 1] = ep_activate4(x, ACT);/|*Elementwise*"
  "shaders/conv2d.comp|s/vec4 v = acc\[i\]\[j\] + b;/vec4 v = acc[i][j];/|*Conv2d*"
  "shaders/conv2d.comp|s/const int iy = int(oy \* STRIDE + ky) - int(p.pad_y);/const int iy = int(oy * STRIDE + ky) - int(p.pad_x);/|*Conv2d*"
  "shaders/conv2d.comp|s/if (ox >= p.wo) break;/if (ox > p.wo) break;/|*Conv2d*"
  "shaders/conv2d.comp|s/#define LOAD_X(i) texelFetch(x_texels, int(i))/#define LOAD_X(i) texelFetch(x_texels, int(i) + 1)/|Texel/Conv2dParity.*"
  "shaders/conv2d.comp|s/#define LOAD_W(i) texelFetch(w_texels, int(i))/#define LOAD_W(i) texelFetch(w_texels, int(i) ^ 1)/|Texel/Conv2dParity.*"
  "shaders/conv2d.comp|s/#define LOAD_X(i) x\[i\]/#define LOAD_X(i) x[i + 1]/|Storage/Conv2dParity.*"
  "shaders/conv2d.comp|s/#define LOAD_W(i) w\[i\]/#define LOAD_W(i) w[i ^ 1u]/|Storage/Conv2dParity.*"
  "shaders/embedding.comp|s/const uint local = id - p.first;/const uint local = id;/|*EmbeddingParity*"
  "shaders/embedding.comp|s/o\[i\] = (w + type_row\[c\]) + pos\[pid \* p.w4 + c\];/o[i] = w + pos[pid * p.w4 + c];/|*EmbeddingParity*"
  "shaders/row_max.comp|s/if (COL_MASK != 0u) v += col_mask\[j\];/if (COL_MASK != 0u) v -= col_mask[j];/|*RowMax*"
  "shaders/row_max.comp|s/m = max(m, v);/m = max(m, v * 0.5);/|*RowMax*"
  "shaders/ground_boxes.comp|s/const vec3 size = max(exp(vec3(d0.w, d1.x, d1.y)), vec3(p.min_size));/const vec3 size = exp(vec3(d0.w, d1.x, d1.y));/|*GroundBoxes*"
  "shaders/ground_boxes.comp|s/w_out\[r\] = w_in\[source\[row\] \* p.words + (r - row \* p.words)\];/w_out[r] = w_in[row * p.words + (r - row * p.words)];/|*GroundBoxes*"
  "shaders/prefix_scan.comp|s/if (i < p.block_count) blocks\[i\] = carry + partial\[t\];/if (i < p.block_count) blocks[i] = partial[t];/|*PrefixScan*"
  "shaders/voxel_hash.comp|s/atomicMin(vals\[s\], counts\[p.point_base\] + i);/atomicMax(vals[s], counts[p.point_base] + i);/|*VoxelHash*"
  "shaders/voxel_hash.comp|s/return float(double(x) \/ double(v));/return x * p.inv_voxel;/|*VoxelHash*"
  "shaders/kernel_map.comp|s/const int center = K1 == 3 ? 1 : 0;/const int center = 1;/|*SparseConv*"
  "shaders/sparse_conv.comp|s/vec4 v = acc\[i\]\[j\] + b;/vec4 v = acc[i][j];/|*SparseConv*"
  "shaders/sparse_conv.comp|s/#define LOAD_X(i) texelFetch(x_texels, int(i))/#define LOAD_X(i) texelFetch(x_texels, int(i) + 1)/|Texel/SparseConvParity.*"
  "shaders/sparse_conv.comp|s/#define LOAD_W(i) texelFetch(w_texels, int(i))/#define LOAD_W(i) texelFetch(w_texels, int(i ^ 1u))/|Texel/SparseConvParity.*"
  "shaders/sparse_conv.comp|s/#define LOAD_W(i) w\[i\]/#define LOAD_W(i) w[i ^ 1u]/|Storage/SparseConvParity.*"
  "shaders/sparse_instance_norm.comp|s/s += d \* d;/s += abs(d);/|*InstanceNorm*"
  "shaders/sparse_max_pool.comp|s/m = any ? max(m, v) : v;/m = max(m, v);/|*MaxPoolParity*"
  "shaders/generative_conv.comp|s/const uint out_row = r \* 8u + child;/const uint out_row = r + child * rows;/|*GenerativeConv*"
  "shaders/sparse_union.comp|s/const uint row = na + prefix\[i\];/const uint row = na + i;/|*Union*"
  "shaders/topk_select.comp|s/key == state\[0\] \&\& equal_prefix\[i\] < state\[2\]/key == state[0]/|*TopK*"
  "shaders/compact_rows.comp|s/if (p.write_source != 0) source\[o\] = i;/if (p.write_source != 0) source[o] = o;/|*TopK*"
  "shaders/head_scores.comp|s/w = w \* (1.0 - abs(qf.z - float(corner.z)) \/ float(T));/w = w;/|*PruneScores*"
  "shaders/sparse_conv.comp|s/(IDENTITY != 0 ? r0 + i : nbr/(IDENTITY != 0 ? r0 : nbr/|*SparseConv*"
  "shaders/depth_points.comp|s/precise double gx = ((p.m64\[0\] \* x + p.m64\[1\] \* y) + p.m64\[2\] \* z) + p.m64\[3\];/precise double gx = (p.m64[0] * x + (p.m64[1] * y + p.m64[2] * z)) + p.m64[3];/|*DepthPoints*"
  "shaders/depth_points.comp|s/precise double d = double(raw) \/ p.shift64\[0\];/precise double d = double(float(raw) \/ float(p.shift64[0]));/|*DepthPoints*"
  "shaders/depth_points.comp|s/precise float x = ((float(u) - p.k32.z) \* d) \/ p.k32.x;/precise float x = ((float(u) + 0.5 - p.k32.z) * d) \/ p.k32.x;/|*DepthPoints*"
  "shaders/depth_points.comp|s/if (n > budget) r = mul_div(k, n, budget);/if (n > budget) r = mul_div(k, n - 1u, budget);/|*DepthPoints*"
  "shaders/depth_points.comp|s/    if (r >= d) {/    if (r > d) {/|*DepthPoints*"
  "shaders/depth_points.comp|s/raw >= p.raw_lo \&\& raw <= p.raw_hi/raw >= p.raw_lo \&\& raw < p.raw_hi/|*DepthPoints*"
  "shaders/depth_points.comp|s/raw != 0u \&\& raw != p.invalid_raw \&\& /raw != 0u \&\& /|*DepthPoints*"
  "shaders/depth_points.comp|s/if (prefix\[mid\] <= r) lo = mid;/if (prefix[mid] < r) lo = mid;/|*DepthPoints*"
  "shaders/depth_points.comp|s/if (i + 1u < pixels \&\& valid_raw(word >> 16))/if (valid_raw(word >> 16))/|*DepthPoints*"
  "shaders/conv3d.comp|s/      vec4 v = acc\[i\]\[j\] + b;/      vec4 v = acc[i][j];/|*Conv3d*"
  "shaders/conv3d.comp|s/#define LOAD_X(i) texelFetch(x_texels, int(i))/#define LOAD_X(i) texelFetch(x_texels, int(i) + 1)/|Texel/Conv3dParity.*"
  "shaders/conv3d.comp|s/row\[s\] = (col_ok \&\& iz >= 0 \&\& iz < int(p.zi))/row[s] = (col_ok \&\& iz >= 0 \&\& iz <= int(p.zi))/|*Conv3d*"
  "shaders/conv3d.comp|s/      if (RESIDUAL == 2) v += res\[out_base + oz\];/      if (RESIDUAL == 2) v += res[out_base];/|*Conv3d*"
  "shaders/conv3d.comp|s/return vec4(unpackHalf2x16(h.x), unpackHalf2x16(h.y));/return vec4(unpackHalf2x16(h.y), unpackHalf2x16(h.x));/|*Conv3d*"
  "shaders/conv3d.comp|s/const uint oc4 = (p.block_offset + block) \* OCV + j;/const uint oc4 = block * OCV + j;/|*Conv3d*"
  "shaders/conv_transpose3d.comp|s/const uint a = tap >> 2, b = (tap >> 1) \& 1u, cz = tap \& 1u;/const uint a = tap \& 1u, b = (tap >> 1) \& 1u, cz = tap >> 2;/|*Conv3d*"
  "shaders/conv_transpose3d.comp|s/const uint o = out_base + 2 \* (iz0 + i);/const uint o = out_base + 2 * iz0 + i;/|*Conv3d*"
  "shaders/dense_grid.comp|s/    if (v > best) {/    if (v >= best) {/|*DenseGrid*"
  "shaders/dense_grid.comp|s/volume\[(p.c4_offset + ch) \* cells + idx\]/volume[ch * cells + idx]/|*DenseGrid*"
  "shaders/view_fusion.comp|s/fused\[ch \* p.capacity + r\] = n > 0u ? sums\[r \* p.c4 + ch\] \/ float(n)/fused[ch * p.capacity + r] = n > 0u ? sums[r * p.c4 + ch] \/ float(n + 1u)/|*GridFusion*"
  "shaders/view_fusion.comp|s/CENTRES != 0 ? intBitsToFloat(c) :/CENTRES != 0 ? intBitsToFloat(c) + vec3(0.02) :/|*GridFusion*"
  "shaders/depth_pyramid.comp|s/return raw != 0u \&\& d >= cam.min_depth \&\& d <= cam.max_depth ? d : 0.0;/return raw != 0u \&\& d >= cam.min_depth ? d : 0.0;/|*DepthPyramid*"
  "shaders/depth_pyramid.comp|s/- dz \* dz \* cam.depth);/);/|*DepthPyramid*"
  "shaders/depth_pyramid.comp|s/const float limit = m + (cam.downsample_abs + cam.downsample_rel \* m);/const float limit = m + 1.0;/|*DepthPyramid*"
  "shaders/depth_pyramid.comp|s/src\[base + wi\], src\[base + wi + 1u\]/src[base + wo], src[base + wo + 1u]/|*DepthPyramid*"
  "shaders/depth_pyramid.comp|s/const vec3 dx = point(u + 1, v, r) - point(u - 1, v, l);/const vec3 dx = point(u + 1, v, r) - point(u, v, z);/|*DepthPyramid*"
  "shaders/depth_pyramid.comp|s/cx_l = (cam.cx + 0.5) \* s - 0.5;/cx_l = cam.cx * s;/|*DepthPyramid*"
  "shaders/icp_reduce.comp|s/      acc\[21 + a\] += wa \* res;/      acc[21 + a] += wa;/|*IcpReduce*"
  "shaders/icp_reduce.comp|s/const float wt = abs(res) <= st.huber ? 1.0 : st.huber \/ abs(res);/const float wt = 1.0;/|*IcpReduce*"
  "shaders/icp_reduce.comp|s/if (cosine < st.min_normal_cos) continue;/if (cosine < -2.0) continue;/|*IcpReduce*"
  "shaders/icp_reduce.comp|s/if (d2 > st.max_distance2) continue;/if (d2 > 4.0 * st.max_distance2) continue;/|*IcpReduce*"
  "shaders/icp_reduce.comp|s/const uint j = uint(fv) \* w + uint(fu);/const uint j = uint(fv) * w + uint(fu) + 1u;/|*IcpReduce*"
  "shaders/icp_reduce.comp|s/else if (e < -0.5 \* qz) m -= 1.0;/else if (e < -0.9 * qz) m -= 1.0;/|*IcpReduce*"
  "shaders/icp_reduce.comp|s/group_sums\[t\]\[k\] += group_sums\[t + half_size\]\[k\];/group_sums[t][k] = group_sums[t + half_size][k];/|*IcpReduce*"
  "shaders/icp_reduce.comp|s/const vec3 qxn = cross(q, nm.xyz);/const vec3 qxn = cross(nm.xyz, q);/|*IcpReduce*"
  "shaders/tsdf_volume.comp|s/for (int k = -1; k <= 1; ++k) {/for (int k = 0; k <= 1; ++k) {/|*TsdfVolume*"
  "shaders/tsdf_volume.comp|s/const bool clear = prev == 0u || tags\[slot\].xyz != b;/const bool clear = prev == 0u;/|*TsdfVolume*"
  "shaders/tsdf_volume.comp|s/if (tags\[slot\].xyz != b) atomicAdd(counts\[1\], 1u);/if (false) atomicAdd(counts[1], 1u);/|*TsdfVolume*"
  "shaders/tsdf_volume.comp|s/\&\& diff >= -fr.trunc) {/\&\& diff >= -2.0 * fr.trunc) {/|*TsdfVolume*"
  "shaders/tsdf_volume.comp|s/word = (min(wt + 1u, fr.max_weight) << 16)/word = ((wt + 1u) << 16)/|*TsdfVolume*"
  "shaders/tsdf_volume.comp|s/precise float f = min(1.0, diff \* fr.inv_trunc);/precise float f = diff * fr.inv_trunc;/|*TsdfVolume*"
  "shaders/tsdf_volume.comp|s/result = za + (zb - za) \* (fa \/ (fa - fb));/result = zb;/|*TsdfVolume*"
  "shaders/tsdf_volume.comp|s/(fb > 0.0 ? 0.5 : -0.5) \* fr.voxel/(fb > 0.0 ? 0.0 : -0.5) * fr.voxel/|*TsdfVolume*"
  "shaders/tsdf_volume.comp|s/\&\& ((za < zb) == (fa > 0.0)))/)/|*TsdfVolume*"
  "shaders/tsdf_volume.comp|s/held = tag.w != 0 \&\& tag.xyz == b;/held = tag.w != 0;/|*TsdfVolume*"
)
status=0
for m in "${mutations[@]}"; do
  IFS='|' read -r file expr filter <<< "$m"
  [[ -n "$only" && "$file" != *"$only"* ]] && continue
  cp "$file" "$file.orig"
  sed -i "$expr" "$file"
  if cmp -s "$file" "$file.orig"; then
    echo "MUTATION DID NOT APPLY: $file: $expr"; status=1
  elif ! cmake --build "$build" > /dev/null 2>&1; then
    echo "build failed for mutation (counts as caught): $file: $expr"
  else
    test_bin=$(find "$build/tests" -name test_ops -type f | head -n 1)
    if EP_VK_DEVICE=llvmpipe "$test_bin" --gtest_filter="$filter" > /dev/null 2>&1; then
      echo "NOT CAUGHT: $file: $expr"; status=1
    else
      echo "caught: $file: $expr"
    fi
  fi
  mv "$file.orig" "$file"
  touch "$file"  # newer than the outputs built from the mutated copy
done
cmake --build "$build" > /dev/null 2>&1
exit $status
