// Matrix multiply / linear layer, fp32 arithmetic:
//   out[M][N] = act(A[M][K] * W + bias[N]) + residual[M][N]
// A, out and residual are row-major with row strides lda, ldo, ldr (floats). W is either [N][K]
// (nn.Linear's weight) or [K][N] (MinkowskiEngine's 1x1 kernel [Cin][Cout]), row stride ldw.
// K and N are multiples of 4 (the caller pads), as are all strides; M is any positive count. A
// batch of independent products (attention heads) steps every operand by its batch stride.
// W may be stored as IEEE halves (fp16_weights; see ops/half.h), arithmetic is fp32 either way;
// on lavapipe fewer loaded words are also faster.
//
// One dispatch per call, or one per chunk of rows when a single product's A, out or residual is
// larger than a storage binding may be. The shader's design and measured speed are described
// in shaders/matmul.comp, docs/lavapipe-performance.md and bench/bench_matmul.cpp.
#pragma once

#include <cstdint>

#include "embodied/core/status.h"
#include "embodied/ops/activation.h"
#include "embodied/vk/graph.h"

namespace ep::ops {

enum class WeightLayout : uint32_t { kNK = 0, kKN = 1 };

// The shader variants (vk/kernel_profile.h picks one; tests and benchmarks force each):
//   kLoop      shaders/matmul.comp: every lane loads its own W (fp16 weights, devices without
//              subgroup shuffles, and the reference point of bench_matmul);
//   kSubgroup  shaders/matmul_sg.comp: W loads shared across a subgroup by shuffles, texel reads,
//              unrolled register tile: the `cpu` profile's choice for fp32 weights;
//   kTiled     shaders/matmul_tiled.comp: 64 x 64 blocks staged in shared memory (`gpu`);
//   kTiledFp16 the same with fp16 arithmetic (`gpu+fp16`, for fp16-stored weights only).
enum class MatmulVariant : uint32_t { kAuto = 0, kLoop, kSubgroup, kTiled, kTiledFp16 };

// The register tile of one invocation (kLoop and kSubgroup). kLoop's defaults measured fastest on
// lavapipe: 8 rows by the widest of 4, 3 or 2 vec4 columns that divides N / 4 (bench_matmul's
// MatmulTile: 8 x 4 beat 8 x 3, 8 x 2 and 4 x 4 by 10 to 30 %; 16 rows and more columns spill
// without gaining). kSubgroup's tiles are compiled variants (matmul.shaders.cmake); 0 = its
// measured default.
struct MatmulTiling {
  uint32_t rows = 0;   // rows of out; 0 = the variant's default
  uint32_t cols4 = 0;  // vec4 columns of out; 0 = chosen from N as above
  bool load64 = true;  // kLoop: read A and W as 64-bit words where the device has shaderInt64
  bool texel = true;   // kSubgroup: read A and W through texel buffers where the views allow
  MatmulVariant variant = MatmulVariant::kAuto;
  uint32_t rows_or_default() const { return rows ? rows : 8; }
  uint32_t cols4_for(uint32_t n) const {
    if (cols4) return cols4;
    const uint32_t n4 = n / 4;
    return n4 % 4 == 0 ? 4 : n4 % 3 == 0 ? 3 : 2;
  }
};

struct MatmulParams {
  uint32_t m = 0, k = 0, n = 0;
  WeightLayout w_layout = WeightLayout::kNK;
  Activation act = Activation::kNone;
  bool bias = false;      // bias[N] (batch stride bias_batch_stride)
  bool residual = false;  // added after the activation
  bool fp16_weights = false;  // W holds halves: w_floats() * 2 bytes
  uint32_t batch = 1;
  // Row strides in floats; 0 means packed (lda = K, ldo = ldr = N, ldw = K or N).
  uint32_t lda = 0, ldw = 0, ldo = 0, ldr = 0;
  // Batch strides in floats; 0 means packed matrices back to back.
  uint64_t a_batch_stride = 0, w_batch_stride = 0, o_batch_stride = 0, r_batch_stride = 0, bias_batch_stride = 0;
  MatmulTiling tiling;

  uint32_t lda_or_default() const { return lda ? lda : k; }
  uint32_t ldw_or_default() const { return ldw ? ldw : (w_layout == WeightLayout::kNK ? k : n); }
  uint32_t ldo_or_default() const { return ldo ? ldo : n; }
  uint32_t ldr_or_default() const { return ldr ? ldr : ldo_or_default(); }
  // Floats spanned by one batch item of each operand, and the batch strides in effect.
  uint64_t a_span() const { return uint64_t(m - 1) * lda_or_default() + k; }
  uint64_t w_span() const;
  uint64_t o_span() const { return uint64_t(m - 1) * ldo_or_default() + n; }
  uint64_t r_span() const { return uint64_t(m - 1) * ldr_or_default() + n; }
  uint64_t a_stride() const { return a_batch_stride ? a_batch_stride : a_span(); }
  uint64_t w_stride() const { return w_batch_stride ? w_batch_stride : w_span(); }
  uint64_t o_stride() const { return o_batch_stride ? o_batch_stride : o_span(); }
  uint64_t r_stride() const { return r_batch_stride ? r_batch_stride : r_span(); }
  uint64_t bias_stride() const { return bias_batch_stride ? bias_batch_stride : n; }
  // Floats each view must hold.
  uint64_t a_floats() const { return (batch - 1) * a_stride() + a_span(); }
  uint64_t w_floats() const { return (batch - 1) * w_stride() + w_span(); }
  uint64_t o_floats() const { return (batch - 1) * o_stride() + o_span(); }
  uint64_t r_floats() const { return (batch - 1) * r_stride() + r_span(); }
  uint64_t bias_floats() const { return (batch - 1) * bias_stride() + n; }
  double flops() const { return 2.0 * batch * m * double(k) * n; }
};

Status validate(const MatmulParams& p);

// The variant record_matmul runs for `p` on a device with this profile and these features.
MatmulVariant matmul_variant(const MatmulParams& p, const vk::KernelProfile& profile, const vk::DeviceFeatures& f);

// `bias` and `residual` are ignored (may be invalid Views) unless enabled in `p`. `out` must not
// overlap A, W or bias; it may be `residual` itself (each element is read, then written, by the
// same invocation).
Status record_matmul(vk::GraphBuilder& g, const MatmulParams& p, vk::View a, vk::View w, vk::View bias,
                     vk::View residual, vk::View out);

// With fp16_weights, `w` holds the weights already rounded to halves and widened to floats.
void matmul_reference(const MatmulParams& p, const float* a, const float* w, const float* bias, const float* residual,
                      float* out);

}  // namespace ep::ops
