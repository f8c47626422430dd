#include "embodied/ops/matmul.h"

#include <algorithm>
#include <cstdio>
#include <numeric>

namespace ep::ops {
namespace {

constexpr uint64_t kMaxIndex = 0xffffffffull;  // 32-bit float indices in the shader

Status record_one(vk::GraphBuilder& g, const MatmulParams& p, vk::View a, vk::View w, vk::View bias, vk::View residual,
                  vk::View out);

// Rows per dispatch so that the A, out and residual bindings fit maxStorageBufferRange, in steps
// that keep every chunk's binding offset aligned; 0 when not even one step fits.
uint32_t rows_per_chunk(const MatmulParams& p, uint64_t limit, uint64_t align) {
  uint64_t step = 1, rows = p.m;
  auto fit = [&](uint64_t ld, uint64_t width) {
    const uint64_t row_bytes = ld * 4;
    step = std::lcm(step, align / std::gcd(align, row_bytes));
    rows = limit < width * 4 ? 0 : std::min(rows, (limit - width * 4) / row_bytes + 1);
  };
  fit(p.lda_or_default(), p.k);
  fit(p.ldo_or_default(), p.n);
  if (p.residual) fit(p.ldr_or_default(), p.n);
  return static_cast<uint32_t>(rows / step * step);
}

}  // namespace

uint64_t MatmulParams::w_span() const {
  return w_layout == WeightLayout::kNK ? uint64_t(n - 1) * ldw_or_default() + k : uint64_t(k - 1) * ldw_or_default() + n;
}

Status validate(const MatmulParams& p) {
  if (p.m == 0 || p.k == 0 || p.n == 0 || p.batch == 0) {
    return Status::error(StatusCode::kInvalidArgument, "matmul: empty product (batch %u, M %u, K %u, N %u)", p.batch, p.m, p.k,
                         p.n);
  }
  if (p.k % 4 || p.n % 4) return Status::error(StatusCode::kInvalidArgument, "matmul: K %u and N %u must be multiples of 4", p.k, p.n);
  const uint32_t lda = p.lda_or_default(), ldo = p.ldo_or_default(), ldr = p.ldr_or_default(), ldw = p.ldw_or_default();
  if (lda < p.k || lda % 4 || ldo < p.n || ldo % 4 || (p.residual && (ldr < p.n || ldr % 4))) {
    return Status::error(StatusCode::kInvalidArgument,
                         "matmul: row strides lda %u, ldo %u, ldr %u must be multiples of 4 and cover a row", lda, ldo, ldr);
  }
  if (ldw % 4 || ldw < (p.w_layout == WeightLayout::kNK ? p.k : p.n)) {
    return Status::error(StatusCode::kInvalidArgument, "matmul: ldw %u must be a multiple of 4 and cover a row", ldw);
  }
  if (p.a_stride() % 4 || p.w_stride() % 4 || p.o_stride() % 4 || (p.residual && p.r_stride() % 4) ||
      (p.bias && p.bias_stride() % 4)) {
    return Status(StatusCode::kInvalidArgument, "matmul: batch strides must be multiples of 4 elements");
  }
  if (p.a_floats() > kMaxIndex || p.w_floats() > kMaxIndex || p.o_floats() > kMaxIndex || p.r_floats() > kMaxIndex ||
      p.bias_floats() > kMaxIndex) {
    return Status(StatusCode::kOutOfRange, "matmul: operand too large for 32-bit indexing");
  }
  const MatmulTiling& t = p.tiling;
  if (t.rows > 16 || t.cols4 > 8) return Status(StatusCode::kInvalidArgument, "matmul: tiling out of range");
  if (p.batch > 65535 || p.n / 4 > 65535) {
    return Status(StatusCode::kOutOfRange, "matmul: batch or column groups exceed the 65535 workgroup limit");
  }
  if (uint64_t(p.m) > 65535ull * 64) return Status(StatusCode::kOutOfRange, "matmul: too many rows");
  return Status::ok();
}

MatmulVariant matmul_variant(const MatmulParams& p, const vk::KernelProfile& profile, const vk::DeviceFeatures& f) {
  if (p.tiling.variant != MatmulVariant::kAuto) return p.tiling.variant;
  if (profile.shared_tiles) {
    return profile.fp16_arithmetic && p.fp16_weights ? MatmulVariant::kTiledFp16 : MatmulVariant::kTiled;
  }
  const bool shuffles = f.subgroup_shuffle && f.subgroup_size >= 4 && f.subgroup_size <= 64;
  return shuffles && !p.fp16_weights ? MatmulVariant::kSubgroup : MatmulVariant::kLoop;
}

Status record_matmul(vk::GraphBuilder& g, const MatmulParams& p, vk::View a, vk::View w, vk::View bias,
                     vk::View residual, vk::View out) {
  EP_RETURN_IF_ERROR(validate(p));
  const vk::DeviceLimits& lim = g.context().limits();
  const uint64_t limit = lim.max_storage_buffer_range;
  const bool too_big = std::max({p.a_floats(), p.o_floats(), p.residual ? p.r_floats() : 0}) * 4 > limit;
  if (!too_big || p.batch > 1) return record_one(g, p, a, w, bias, residual, out);  // the graph checks the rest
  // One product larger than a binding: split its rows over several dispatches.
  const uint32_t chunk = rows_per_chunk(p, limit, std::max<uint64_t>(lim.min_storage_offset_alignment, 4));
  if (chunk == 0) return Status(StatusCode::kUnsupported, "matmul: a row of A or out exceeds maxStorageBufferRange");
  for (uint32_t m0 = 0; m0 < p.m; m0 += chunk) {
    MatmulParams part = p;
    part.m = std::min(chunk, p.m - m0);
    EP_RETURN_IF_ERROR(record_one(g, part, a.at(uint64_t(m0) * p.lda_or_default() * 4), w, bias,
                                  p.residual ? residual.at(uint64_t(m0) * p.ldr_or_default() * 4) : residual,
                                  out.at(uint64_t(m0) * p.ldo_or_default() * 4)));
  }
  return Status::ok();
}

namespace {

// kSubgroup tiles compiled in matmul.shaders.cmake; the default measured fastest on lavapipe.
constexpr uint32_t kSubgroupTiles[][2] = {{4, 4}, {2, 8}, {4, 8}, {8, 4}, {4, 2}, {2, 4}, {4, 1}, {8, 2}};

bool subgroup_tile_exists(uint32_t rows, uint32_t cols4) {
  for (const auto& t : kSubgroupTiles)
    if (t[0] == rows && t[1] == cols4) return true;
  return false;
}

Status record_one(vk::GraphBuilder& g, const MatmulParams& p, vk::View a, vk::View w, vk::View bias, vk::View residual,
                  vk::View out) {
  const MatmulTiling& t = p.tiling;
  if (!p.bias) bias = w;
  if (!p.residual) residual = a;
  const vk::Arg args[] = {vk::in(a, p.a_floats() * 4), vk::in(w, p.w_floats() * (p.fp16_weights ? 2 : 4)),
                          vk::in(bias, p.bias ? p.bias_floats() * 4 : 16), vk::in(residual, p.residual ? p.r_floats() * 4 : 16),
                          vk::out(out, p.o_floats() * 4)};
  const vk::Context& ctx = g.context();
  const vk::DeviceFeatures& f = ctx.features();
  const MatmulVariant variant = matmul_variant(p, ctx.profile(), f);
  const uint32_t layout = static_cast<uint32_t>(p.w_layout), act = static_cast<uint32_t>(p.act);
  const uint32_t push[12] = {p.m,
                             p.k / 4,
                             p.n / 4,
                             p.lda_or_default() / 4,
                             p.ldw_or_default() / 4,
                             p.ldo_or_default() / 4,
                             p.ldr_or_default() / 4,
                             static_cast<uint32_t>(p.a_stride() / 4),
                             static_cast<uint32_t>(p.w_stride() / 4),
                             static_cast<uint32_t>(p.o_stride() / 4),
                             static_cast<uint32_t>(p.r_stride() / 4),
                             static_cast<uint32_t>(p.bias_stride() / 4)};
  if (variant == MatmulVariant::kTiled || variant == MatmulVariant::kTiledFp16) {
    const char* shader = variant == MatmulVariant::kTiledFp16 ? (p.fp16_weights ? "matmul_tiled_fp16_f16w" : "matmul_tiled_fp16")
                                                              : (p.fp16_weights ? "matmul_tiled_f16w" : "matmul_tiled");
    if (variant == MatmulVariant::kTiledFp16 && !f.float16) {
      return Status(StatusCode::kUnsupported, "matmul: fp16 arithmetic needs shaderFloat16");
    }
    const vk::SpecConstants spec = {layout, act, p.bias ? 1u : 0u, p.residual ? 1u : 0u};
    return g.dispatch(shader, spec, args, push, sizeof(push), {vk::div_up(p.m, 64), vk::div_up(p.n / 4, 16), p.batch});
  }
  if (variant == MatmulVariant::kSubgroup) {
    if (p.fp16_weights) return Status(StatusCode::kUnsupported, "matmul: the subgroup variant reads fp32 weights only");
    if (!f.subgroup_shuffle) return Status(StatusCode::kUnsupported, "matmul: the subgroup variant needs subgroup shuffles");
    const uint32_t rows = t.rows ? t.rows : 4, cols4 = t.cols4 ? t.cols4 : 4;
    if (!subgroup_tile_exists(rows, cols4)) {
      return Status::error(StatusCode::kInvalidArgument, "matmul: no subgroup tile %ux%u", rows, cols4);
    }
    const vk::DeviceLimits& lim = ctx.limits();
    const uint64_t align = std::max<uint64_t>(lim.min_texel_offset_alignment, 16), max_bytes = lim.max_texel_buffer_elements * 16;
    const bool texel = t.texel && f.texel_rgba32f && a.offset % align == 0 && w.offset % align == 0 &&
                       p.a_floats() * 4 <= max_bytes && p.w_floats() * 4 <= max_bytes;
    char shader[40];
    std::snprintf(shader, sizeof(shader), "matmul_sg_r%u_c%u%s", rows, cols4, texel ? "_texel" : "");
    const uint32_t sg = f.subgroup_size, groups_x = vk::div_up(p.m, rows);
    const uint32_t local = std::clamp((groups_x + sg - 1) / sg * sg, sg, 64u);
    const vk::SpecConstants spec = {layout, act, p.bias ? 1u : 0u, p.residual ? 1u : 0u, sg, local};
    return g.dispatch(shader, spec, args, push, sizeof(push), {vk::div_up(groups_x, local), vk::div_up(p.n / 4, cols4), p.batch});
  }
  if (t.rows_or_default() > 16 || t.cols4_for(p.n) > 4) return Status(StatusCode::kInvalidArgument, "matmul: tiling out of range");
  const uint32_t rows = t.rows_or_default(), cols4 = t.cols4_for(p.n);
  const vk::SpecConstants spec = {rows, cols4, layout, act, p.bias ? 1u : 0u, p.residual ? 1u : 0u};
  const vk::Groups groups = {vk::div_up(vk::div_up(p.m, rows), 64), vk::div_up(p.n / 4, cols4), p.batch};
  const bool load64 = t.load64 && g.context().limits().shader_int64;
  const char* shader = p.fp16_weights ? (load64 ? "matmul_f16w_l64" : "matmul_f16w") : (load64 ? "matmul_l64" : "matmul");
  return g.dispatch(shader, spec, args, push, sizeof(push), groups);
}

}  // namespace

void matmul_reference(const MatmulParams& p, const float* a, const float* w, const float* bias, const float* residual,
                      float* out) {
  const uint32_t lda = p.lda_or_default(), ldw = p.ldw_or_default(), ldo = p.ldo_or_default(), ldr = p.ldr_or_default();
  for (uint32_t b = 0; b < p.batch; ++b) {
    const float* ab = a + b * p.a_stride();
    const float* wb = w + b * p.w_stride();
    float* ob = out + b * p.o_stride();
    for (uint32_t i = 0; i < p.m; ++i) {
      for (uint32_t j = 0; j < p.n; ++j) {
        double s = 0;  // double: the reference is the exact product, rounded once
        for (uint32_t kk = 0; kk < p.k; ++kk) {
          const float wv = p.w_layout == WeightLayout::kNK ? wb[uint64_t(j) * ldw + kk] : wb[uint64_t(kk) * ldw + j];
          s += double(ab[uint64_t(i) * lda + kk]) * wv;
        }
        float v = static_cast<float>(s);
        if (p.bias) v += bias[b * p.bias_stride() + j];
        v = activate(v, p.act);
        if (p.residual) v += residual[b * p.r_stride() + uint64_t(i) * ldr + j];
        ob[uint64_t(i) * ldo + j] = v;
      }
    }
  }
}

}  // namespace ep::ops
