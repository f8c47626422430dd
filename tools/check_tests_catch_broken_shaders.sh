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
  "shaders/conv2d.comp|s/(p.w_batches == 1 ? 0 : n)/(p.w_batches == 1 ? 0 : 0)/|Winograd*/Conv2dParity.*"
  "shaders/winograd.comp|s/  r\[3\] = -2.0 \* d\[1\] - d\[2\] + 2.0 \* d\[3\] + d\[4\];/  r[3] = -2.0 * d[1] - d[2] + 2.0 * d[3] - d[4];/|Winograd*/Conv2dParity.*"
  "shaders/winograd.comp|s/  r\[3\] = b + 8.0 \* e + m\[5\];/  r[3] = b + 8.0 * e;/|Winograd*/Conv2dParity.*"
  "shaders/winograd.comp|s/  r\[2\] = d\[2\] - d\[1\];/  r[2] = d[2] + d[1];/|Winograd*/Conv2dParity.*"
  "shaders/winograd.comp|s/  r\[1\] = m\[1\] - m\[2\] - m\[3\];/  r[1] = m[1] - m[2];/|Winograd*/Conv2dParity.*"
  "shaders/winograd.comp|s/const bool x_ok = ix >= 0 \&\& ix < int(p.w);/const bool x_ok = ix >= 0 \&\& ix <= int(p.w);/|Winograd*/Conv2dParity.*"
  "shaders/winograd.comp|s/      if (oy < p.h \&\& ox < p.w) {/      if (oy < p.h) {/|Winograd*/Conv2dParity.*"
  "shaders/winograd.comp|s/        if (RESIDUAL != 0) v += res\[at\];/        if (RESIDUAL != 0) v += res[at - ox];/|Winograd*/Conv2dParity.*"
  "shaders/winograd.comp|s/#define LOAD_X(i) texelFetch(x_texels, int(i))/#define LOAD_X(i) texelFetch(x_texels, int(i) + 1)/|WinogradTexel/Conv2dParity.*"
  "shaders/embedding.comp|s/const uint local = id - p.first;/const uint local = id;/|*EmbeddingParity*"
  "shaders/matmul_sg.comp|s/    waddr\[r\] = W_KN == 1u ? w0 + i \* p.ldw4 + col : w0 + (col \* 4u + i) \* p.ldw4;/    waddr[r] = W_KN == 1u ? w0 + i * p.ldw4 + col : w0 + col * 4u * p.ldw4;/|Subgroup/MatmulParity.*"
  "shaders/matmul_sg.comp|s/        \[\[unroll\]\] for (uint j = 0u; j < 4u; ++j) wk\[j\] = vec4(t\[0\]\[j\], t\[1\]\[j\], t\[2\]\[j\], t\[3\]\[j\]);/        [[unroll]] for (uint j = 0u; j < 4u; ++j) wk[j] = t[j];/|Subgroup/MatmulParity.*"
  "shaders/matmul_sg.comp|s/  const uint wstep = W_KN == 1u ? 4u \* p.ldw4 : 1u;/  const uint wstep = W_KN == 1u ? p.ldw4 : 1u;/|Subgroup/MatmulParity.*"
  "shaders/matmul_sg.comp|s/arow\[r\] = a0 + min(m0 + r, p.m - 1u) \* p.lda4;/arow[r] = a0 + min(m0 + r, p.m) * p.lda4;/|Subgroup/MatmulParity.*"
  "shaders/matmul_sg.comp|s/#define LOAD_A(i) texelFetch(a_texels, int(i))/#define LOAD_A(i) texelFetch(a_texels, int(i) ^ 1)/|Subgroup/MatmulParity.*"
  "shaders/matmul_sg.comp|s/#define LOAD_W(i) w\[i\]/#define LOAD_W(i) w[i ^ 1u]/|Subgroup/MatmulParity.*"
  "shaders/matmul_tiled.comp|s/      const uint k = q0 \* 4u + t \/ 16u, col = col4_0 + t % 16u;/      const uint k = q0 * 4u + t \/ 16u, col = col4_0 + t % 8u;/|Tiled*/MatmulParity.*"
  "shaders/matmul_tiled.comp|s/w_tile\[(t % 4u) \* 4u + j\]\[t \/ 16u\]\[(t \/ 4u) % 4u\] = SFLOAT(v\[j\]);/w_tile[(t % 4u) * 4u + j][t \/ 16u][t % 4u] = SFLOAT(v[j]);/|Tiled*/MatmulParity.*"
  "shaders/matmul_tiled.comp|s/      const vec4 v = row < p.m \&\& q < p.k4 ? a\[a0 + row \* p.lda4 + q\] : vec4(0.0);/      const vec4 v = row < p.m ? a[a0 + row * p.lda4 + q] : vec4(0.0);/|Tiled*/MatmulParity.*"
  "shaders/matmul_tiled.comp|s/    \[\[unroll\]\] for (uint i = 0u; i < 4u; ++i) acc\[i\] += vec4(part\[i\]);/    [[unroll]] for (uint i = 0u; i < 4u; ++i) acc[i] = vec4(part[i]);/|TiledFp16/MatmulParity.*"
  "shaders/softmax.comp|s/  const float inv = 1.0 \/ subgroupAdd(s);/  const float inv = 1.0 \/ s;/|Subgroup/SoftmaxParity.*"
  "shaders/softmax.comp|s/  m = subgroupMax(m);/  m = subgroupMin(m);/|Subgroup/SoftmaxParity.*"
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
  "shaders/sparse_gemm.comp|s/    if (nbr\[o \* K + k\] != kNone) lists/    if (nbr[o * K + k] != kNone \&\& k != 0u) lists/|GatherGemm*/SparseConvParity.*"
  "shaders/sparse_gemm.comp|s/    if (RESIDUAL != 0) v += res\[i\];/    if (RESIDUAL != 0) v -= res[i];/|GatherGemm*/SparseConvParity.*"
  "shaders/sparse_gemm.comp|s/      y\[dst\[i\] \* p.c4out + oc4\] += acc\[i\]\[j\];/      y[dst[i] * p.c4out + oc4] = acc[i][j];/|GatherGemm*/SparseConvParity.*"
  "shaders/sparse_gemm.comp|s/    src\[i\] = dst\[i\] != kNone ? nbr\[dst\[i\] \* K + p.tap\] : kNone;/    src[i] = dst[i] != kNone ? nbr[dst[i] * K] : kNone;/|GatherGemm*/SparseConvParity.*"
  "shaders/sparse_gemm.comp|s/    y\[i\] = ep_activate4(y\[i\], ACT);/    y[i] = y[i];/|GatherGemm*/SparseConvParity.*"
  "shaders/sparse_gemm.comp|s/#define LOAD_W(i) texelFetch(w_texels, int(i))/#define LOAD_W(i) texelFetch(w_texels, int(i) ^ 1)/|GatherGemmTexel/SparseConvParity.*"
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
  "shaders/conv3d.comp|s/          mine\[2 \* r + 1\] = vec4(unpackHalf2x16(h.z), unpackHalf2x16(h.w));/          mine[2 * r + 1] = vec4(unpackHalf2x16(h.w), unpackHalf2x16(h.z));/|Texel/Conv3dParity.*"
  "shaders/conv3d.comp|s/vec4 w_at(uint i) { return texelFetch(w_texels, int(i)); }/vec4 w_at(uint i) { return texelFetch(w_texels, int(i ^ 1u)); }/|Texel/Conv3dParity.*"
  "shaders/conv_transpose3d.comp|s/#define LOAD_X(i) texelFetch(x_texels, int(i))/#define LOAD_X(i) texelFetch(x_texels, int(i) + 1)/|Texel/Conv3dParity.*"
  "shaders/conv_transpose3d.comp|s/      mine\[2 \* r + 1\] = vec4(unpackHalf2x16(h.z), unpackHalf2x16(h.w));/      mine[2 * r + 1] = vec4(unpackHalf2x16(h.w), unpackHalf2x16(h.z));/|Texel/Conv3dParity.*"
  "shaders/conv_transpose3d.comp|s/const uint a = tap >> 2, b = (tap >> 1) \& 1u, cz = tap \& 1u;/const uint a = tap \& 1u, b = (tap >> 1) \& 1u, cz = tap >> 2;/|*Conv3d*"
  "shaders/conv_transpose3d.comp|s/const uint o = out_base + 2 \* (iz0 + i);/const uint o = out_base + 2 * iz0 + i;/|*Conv3d*"
  "shaders/dense_grid.comp|s/    if (v > best) {/    if (v >= best) {/|*DenseGrid*"
  "shaders/dense_grid.comp|s/volume\[(p.c4_offset + ch) \* cells + idx\]/volume[ch * cells + idx]/|*DenseGrid*"
  "shaders/view_fusion.comp|s/fused\[ch \* p.capacity + r\] = n > 0u ? sums\[r \* p.c4 + ch\] \/ float(n)/fused[ch * p.capacity + r] = n > 0u ? sums[r * p.c4 + ch] \/ float(n + 1u)/|*GridFusion*"
  "shaders/view_fusion.comp|s/CENTRES != 0 ? intBitsToFloat(c) :/CENTRES != 0 ? intBitsToFloat(c) + vec3(0.02) :/|*GridFusion*"
  "shaders/view_fusion.comp|s/if (new_row ? slot_active : is_new_view)/if (new_row ? is_new_view : is_new_view)/|*SparseFusion*"
  "shaders/voxel_evict.comp|s/d2 <= radius \* radius/d2 <= radius/|*VoxelEvict*"
  "shaders/voxel_evict.comp|s/const uint k = kept > p.room ? kept - p.room : 0u;/const uint k = 0u;/|*VoxelEvict*"
  "shaders/voxel_evict.comp|s/if (prefix\[i\] < k) return;/if (prefix[i] > k + 100000u) return;/|*VoxelEvict*"
  "shaders/voxel_evict.comp|s/        rows\[s\] = i;/        rows[s] = i + 1u;/|*VoxelEvict*"
  "shaders/row_carry.comp|s/    fresh\[j\] = 0u;/    fresh[j] = 1u;/|*RowCarry*:*SparseFusion*"
  "shaders/row_carry.comp|s/scratch_words\[j\] = words\[i\];/scratch_words[j] = words[j];/|*RowCarry*"
  "shaders/voxel_evict.comp|s/points\[i\].w = within_radius(points\[i\].xyz) ? 0.0 : 1.0;/points[i].w = 0.0;/|*VoxelEvict*"
  "shaders/voxel_hash.comp|s/if (points\[i\].w != 0.0) {/if (false) {/|*VoxelEvict*"
  "shaders/include/voxel_hash.glsl|s/  return uint(h) \& mask;/  return uint((key * 0x9E3779B97F4A7C15ul) >> 32) \& mask;/|*LongStructured*"
  "shaders/winograd3d_input.comp|s/const vec4 a = d0 - d2, b = d1 + d2/const vec4 a = d0 + d2, b = d1 + d2/|*Winograd3d*"
  "shaders/winograd3d_input.comp|s/(col_ok \&\& iz >= 0 \&\& iz < int(p.zi))/(col_ok \&\& iz >= 0 \&\& iz <= int(p.zi))/|*Winograd3d*"
  "shaders/winograd3d_input.comp|s/const uint base = (p.c_first + cl)/const uint base = (cl)/|*Winograd3d*"
  "shaders/winograd3d_gemm.comp|s/acc\[i\]\[j\] = fma(w, vec4(x\[i\]\[ci\]), acc\[i\]\[j\]);/acc[i][j] = fma(w, vec4(x[i][0]), acc[i][j]);/|*Winograd3d*"
  "shaders/winograd3d_gemm.comp|s/const uint v_chunk = ((c0 \/ p.cc) \* 64 + point)/const uint v_chunk = (point)/|*Winograd3d*"
  "shaders/winograd3d_gemm.comp|s/mine\[2 \* r + 1\] = vec4(unpackHalf2x16(h.z), unpackHalf2x16(h.w));/mine[2 * r + 1] = vec4(unpackHalf2x16(h.w), unpackHalf2x16(h.z));/|*Winograd3d*"
  "shaders/winograd3d_gemm.comp|s/m\[(point \* p.ocv + block \* MO + j) \* p.tpad + ti\]/m[(point * p.ocv + j) * p.tpad + ti]/|*Winograd3d*"
  "shaders/winograd3d_output.comp|s/b = m1 - m2 - m3;/b = m1 - m2 + m3;/|*Winograd3d*"
  "shaders/winograd3d_output.comp|s/        if (RESIDUAL == 1) v += res\[o\];/        if (RESIDUAL == 1) v += res[o + 1];/|*Winograd3d*"
  "shaders/winograd3d_output.comp|s/const uint chunk_base = (oc4 \/ p.occ) \* 64/const uint chunk_base = (oc4 \/ p.occ) * 32/|*Winograd3d*"
)
status=0
# An interrupted run must not leave a mutated shader behind.
current=""
restore() { if [[ -n "$current" && -f "$current.orig" ]]; then mv "$current.orig" "$current"; touch "$current"; fi; }
trap 'restore; exit 130' INT TERM
trap restore EXIT
for m in "${mutations[@]}"; do
  IFS='|' read -r file expr filter <<< "$m"
  [[ -n "$only" && "$file" != *"$only"* ]] && continue
  current="$file"
  cp "$file" "$file.orig"
  sed -i "$expr" "$file"
  if cmp -s "$file" "$file.orig"; then
    echo "MUTATION DID NOT APPLY: $file: $expr"; status=1
  elif ! cmake --build "$build" --target test_ops > /dev/null 2>&1; then  # the only binary it runs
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
  current=""
done
cmake --build "$build" --target test_ops > /dev/null 2>&1
exit $status
