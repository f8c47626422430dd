#include "embodied/ops/sparse_conv.h"

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstring>

#include "embodied/ops/kernel_map.h"
#include "embodied/ops/prefix_scan.h"

namespace ep::ops {
namespace {

struct Push {
  uint32_t c4in, c4out, out_count, out_capacity, block_offset;
};
constexpr uint32_t kLocal = 64;
uint32_t c4of(uint32_t c) { return (c + 3) / 4; }
uint32_t blocks(const SparseConvParams& p, SparseConvTile t) { return (c4of(p.cout) + t.ocv - 1) / t.ocv; }
uint64_t block_weight_bytes(const SparseConvParams& p, SparseConvTile t) {
  return uint64_t(p.volume) * c4of(p.cin) * t.ocv * 64;
}

}  // namespace

SparseConvTile sparse_conv_tile(const SparseConvParams& p) {
  if (p.tile.rows && p.tile.ocv) return p.tile;
  // From bench/bench_sparse_conv on lavapipe with texel reads (the default): wide tiles (4 rows
  // x 8 output vec4s per lane) run 1.6-1.8x faster than 2 x 2 at the full-width shapes; narrower
  // outputs take the widest tile they fill. The storage-buffer fallback runs the same tiles.
  const uint32_t c4out = c4of(p.cout);
  if (c4out >= 8) return {4, 8};
  if (c4out >= 4) return {4, 4};
  if (c4out == 1) return {4, 1};
  return {2, 2};
}

bool sparse_conv_texel_path(const vk::DeviceLimits& lim, const vk::DeviceFeatures& f, const SparseConvParams& p,
                            uint64_t input_offset, uint64_t input_bytes, uint64_t weights_offset) {
  if (!p.texel || !f.texel_rgba32f) return false;
  const SparseConvTile t = sparse_conv_tile(p);
  const uint64_t max_bytes = lim.max_texel_buffer_elements * 16;
  const uint64_t align = std::max<uint64_t>(lim.min_texel_offset_alignment, 16);
  const uint64_t block_bytes = block_weight_bytes(p, t);
  const bool split = uint64_t(blocks(p, t)) * block_bytes > max_bytes;
  return input_bytes <= max_bytes && input_bytes % 16 == 0 && block_bytes <= max_bytes && input_offset % align == 0 &&
         weights_offset % align == 0 && (!split || block_bytes % align == 0);
}

uint64_t sparse_feature_bytes(uint32_t rows, uint32_t channels) { return uint64_t(rows) * c4of(channels) * 16; }

uint64_t sparse_conv_packed_weight_floats(const SparseConvParams& p) {
  const SparseConvTile t = sparse_conv_tile(p);
  return uint64_t(blocks(p, t)) * p.volume * c4of(p.cin) * t.ocv * 16;
}

uint64_t sparse_conv_packed_bias_floats(const SparseConvParams& p) {
  const SparseConvTile t = sparse_conv_tile(p);
  return uint64_t(blocks(p, t)) * t.ocv * 4;
}

Status pack_sparse_conv_weights(const SparseConvParams& p, const float* w, const float* bias, std::span<float> pw,
                                std::span<float> pb) {
  if (pw.size() != sparse_conv_packed_weight_floats(p) || pb.size() != sparse_conv_packed_bias_floats(p)) {
    return Status(StatusCode::kInvalidArgument, "sparse conv: packed weight buffers have the wrong size");
  }
  const SparseConvTile t = sparse_conv_tile(p);
  std::memset(pw.data(), 0, pw.size_bytes());
  std::memset(pb.data(), 0, pb.size_bytes());
  const uint32_t cin4 = c4of(p.cin);
  for (uint32_t o = 0; o < p.cout; ++o) {
    const uint32_t oc4 = o / 4, lane = o % 4, block = oc4 / t.ocv, j = oc4 % t.ocv;
    pb[oc4 * 4 + lane] = bias ? bias[o] : 0.f;
    for (uint32_t k = 0; k < p.volume; ++k) {
      for (uint32_t i = 0; i < p.cin; ++i) {
        const uint64_t vec = (((uint64_t(block) * p.volume + k) * cin4 + i / 4) * t.ocv + j) * 4 + i % 4;
        pw[vec * 4 + lane] = w[(uint64_t(k) * p.cin + i) * p.cout + o];
      }
    }
  }
  return Status::ok();
}

SparseConvParams::Algorithm sparse_conv_algorithm(const SparseConvParams& p) {
  if (p.identity || p.volume == 1) return SparseConvParams::Algorithm::kFused;
  if (p.algorithm != SparseConvParams::Algorithm::kAuto) return p.algorithm;
  // bench/bench_sparse_conv on lavapipe (27 taps, ~11 present per row): the gather-GEMM form is
  // 1.1-1.2x faster at 128 input channels, 1.6x at 256, 2.4x at 512, and 0.85x at 64 (its
  // per-offset read-modify-write of the output rows costs more than the skipped taps save).
  // On generated children (~15 taps per row) the fused kernel is 1.15x faster at 128 channels
  // and level at 256 (head_l*_children).
  const uint32_t gemm_from = p.generated_map ? 256 : 128;
  return p.cin >= gemm_from ? SparseConvParams::Algorithm::kGatherGemm : SparseConvParams::Algorithm::kFused;
}

namespace {

struct GemmPush {
  uint32_t c4in, c4out, out_count, out_capacity, block_offset, tap;
};

Status record_gather_gemm(vk::GraphBuilder& g, const SparseConvParams& p, vk::View input, vk::View nbr,
                          vk::View weights, vk::View bias, vk::View residual, vk::View output, vk::View counts) {
  const SparseConvTile t = sparse_conv_tile(p);
  const vk::DeviceFeatures& f = g.context().features();
  const vk::DeviceLimits& lim = g.context().limits();
  if (!f.subgroup_shuffle || f.subgroup_size < 4 || kLocal % f.subgroup_size != 0) {
    return Status(StatusCode::kUnsupported, "sparse conv: the gather-GEMM form needs subgroup shuffles");
  }
  const uint64_t in_bytes = g.tensor_bytes(input.tensor) - input.offset;
  const bool texel = sparse_conv_texel_path(lim, f, p, input.offset, in_bytes, weights.offset);
  const uint32_t total_blocks = blocks(p, t);
  const uint64_t block_bytes = block_weight_bytes(p, t);
  const uint64_t max_range = texel ? lim.max_texel_buffer_elements * 16 : lim.max_storage_buffer_range;
  const uint32_t per_dispatch = static_cast<uint32_t>(std::min<uint64_t>(total_blocks, max_range / block_bytes));
  if (!per_dispatch) return Status(StatusCode::kUnsupported, "sparse conv: one output block exceeds a binding");
  const uint64_t out_bytes = sparse_feature_bytes(p.out_capacity, p.cout);
  const uint64_t bias_bytes = sparse_conv_packed_bias_floats(p) * 4;
  const uint64_t list_bytes = uint64_t(p.volume) * p.out_capacity * 4, nbr_bytes = uint64_t(p.out_capacity) * p.volume * 4;
  const vk::View lists = g.tensor("sparse gemm lists", list_bytes, vk::MemoryCategory::kActivations);
  const vk::View list_counts = g.tensor("sparse gemm list counts", (p.volume + 3) / 4 * 16, vk::MemoryCategory::kActivations);
  const vk::SpecConstants spec{p.volume, static_cast<uint32_t>(p.act), p.residual ? 1u : 0u, f.subgroup_size};
  auto args_for = [&](vk::View w, uint64_t w_bytes, vk::Access out_access) {
    return std::array<vk::Arg, 9>{vk::in(input, in_bytes),
                                  vk::in(w, w_bytes),
                                  vk::in(bias, bias_bytes),
                                  p.residual ? vk::in(residual, out_bytes) : vk::in(bias, bias_bytes),
                                  vk::Arg{output.tensor, out_access, output.offset, out_bytes},
                                  vk::in(nbr, nbr_bytes),
                                  vk::inout(lists, list_bytes),
                                  vk::inout(list_counts, (p.volume + 3) / 4 * 16),
                                  vk::in(counts, uint64_t(p.out_count_index + 1) * 4)};
  };
  // Per-row passes (lists, bias, activation): one invocation per output row.
  vk::View row_args = g.tensor("sparse gemm row args", 12, vk::MemoryCategory::kActivations);
  EP_RETURN_IF_ERROR(record_indirect_args(g, counts, p.out_count_index, kLocal, p.out_capacity, row_args));
  g.fill(list_counts.tensor, list_counts.offset, (p.volume + 3) / 4 * 16, 0);
  const GemmPush rows_push{c4of(p.cin), c4of(p.cout), p.out_count_index, p.out_capacity, 0, 0};
  auto lists_args = args_for(weights, 16, vk::Access::kRead);
  lists_args[4] = vk::in(output, out_bytes);
  EP_RETURN_IF_ERROR(g.dispatch_indirect("sparse_gemm_lists", spec, lists_args, &rows_push, sizeof(rows_push),
                                         row_args.tensor, row_args.offset));
  auto init_args = args_for(weights, 16, vk::Access::kWrite);
  EP_RETURN_IF_ERROR(g.dispatch_indirect("sparse_gemm_init", spec, init_args, &rows_push, sizeof(rows_push),
                                         row_args.tensor, row_args.offset));
  char shader[64];
  std::snprintf(shader, sizeof(shader), "sparse_gemm_r%u_oc%u%s%.*s", t.rows, t.ocv, texel ? "_texel" : "",
                int(p.gemm_kernel_suffix.size()), p.gemm_kernel_suffix.data());
  for (uint32_t first = 0; first < total_blocks; first += per_dispatch) {
    const uint32_t count = std::min(per_dispatch, total_blocks - first);
    const auto accum_args = args_for(weights.at(first * block_bytes), count * block_bytes, vk::Access::kReadWrite);
    // Every offset's group counts in one dispatch (a dispatch costs lavapipe more than its work).
    vk::View args = g.tensor("sparse gemm args", uint64_t(p.volume) * 12, vk::MemoryCategory::kActivations);
    EP_RETURN_IF_ERROR(record_indirect_args(g, list_counts, 0, kLocal * t.rows, p.out_capacity, args, count, p.volume));
    for (uint32_t k = 0; k < p.volume; ++k) {
      const GemmPush push{c4of(p.cin), c4of(p.cout), p.out_count_index, p.out_capacity, first, k};
      EP_RETURN_IF_ERROR(g.dispatch_indirect(shader, spec, accum_args, &push, sizeof(push), args.tensor, args.offset + 12 * k));
    }
  }
  if (p.act == Activation::kNone) return Status::ok();
  auto act_args = args_for(weights, 16, vk::Access::kReadWrite);
  return g.dispatch_indirect("sparse_gemm_act", spec, act_args, &rows_push, sizeof(rows_push), row_args.tensor,
                             row_args.offset);
}

}  // namespace

Status record_sparse_conv(vk::GraphBuilder& g, const SparseConvParams& p, vk::View input, vk::View nbr,
                          vk::View weights, vk::View bias, vk::View residual, vk::View output, vk::View counts) {
  if (!p.volume || !p.cin || !p.cout || !p.out_capacity) {
    return Status(StatusCode::kInvalidArgument, "sparse conv: volume, channels and capacity must be positive");
  }
  if (p.residual && !residual.valid()) return Status(StatusCode::kInvalidArgument, "sparse conv: residual missing");
  if (p.identity && p.volume != 1) return Status(StatusCode::kInvalidArgument, "sparse conv: identity needs volume 1");
  if (sparse_conv_algorithm(p) == SparseConvParams::Algorithm::kGatherGemm) {
    return record_gather_gemm(g, p, input, nbr, weights, bias, residual, output, counts);
  }
  if (p.identity) nbr = bias;  // bound but not read
  const SparseConvTile t = sparse_conv_tile(p);
  const vk::DeviceFeatures& f = g.context().features();
  const vk::DeviceLimits& lim = g.context().limits();
  const bool shared = p.shared_weights && f.subgroup_shuffle && f.subgroup_size >= 4 && kLocal % f.subgroup_size == 0;
  const uint64_t in_bytes = g.tensor_bytes(input.tensor) - input.offset;
  const bool texel = sparse_conv_texel_path(lim, f, p, input.offset, in_bytes, weights.offset);
  char shader[48];
  std::snprintf(shader, sizeof(shader), "sparse_conv_r%u_oc%u%s%s", t.rows, t.ocv, texel ? "_texel" : "",
                shared ? "" : "_plain");
  const uint32_t total_blocks = blocks(p, t);
  const uint64_t block_bytes = block_weight_bytes(p, t);
  const uint64_t max_range = texel ? lim.max_texel_buffer_elements * 16 : lim.max_storage_buffer_range;
  const uint32_t per_dispatch = static_cast<uint32_t>(std::min<uint64_t>(total_blocks, max_range / block_bytes));
  if (!per_dispatch) return Status(StatusCode::kUnsupported, "sparse conv: one output block exceeds a binding");
  const uint64_t out_bytes = sparse_feature_bytes(p.out_capacity, p.cout);
  const uint64_t bias_bytes = sparse_conv_packed_bias_floats(p) * 4;
  const vk::SpecConstants spec{p.volume, static_cast<uint32_t>(p.act), p.residual ? 1u : 0u, shared ? f.subgroup_size : 1u,
                               p.identity ? 1u : 0u};
  for (uint32_t first = 0; first < total_blocks; first += per_dispatch) {
    const uint32_t count = std::min(per_dispatch, total_blocks - first);
    vk::View args = g.tensor("sparse conv args", 12, vk::MemoryCategory::kActivations);
    EP_RETURN_IF_ERROR(record_indirect_args(g, counts, p.out_count_index, kLocal * t.rows, p.out_capacity, args, count));
    const Push push{c4of(p.cin), c4of(p.cout), p.out_count_index, p.out_capacity, first};
    const vk::Arg a[] = {
        vk::in(input, in_bytes),
        p.identity ? vk::in(bias, bias_bytes) : vk::in(nbr, uint64_t(p.out_capacity) * p.volume * 4),
        vk::in(weights.at(first * block_bytes), count * block_bytes),
        vk::in(bias, bias_bytes),
        p.residual ? vk::in(residual, out_bytes) : vk::in(bias, bias_bytes),
        vk::out(output, out_bytes),
        vk::in(counts, uint64_t(p.out_count_index + 1) * 4),
    };
    EP_RETURN_IF_ERROR(g.dispatch_indirect(shader, spec, a, &push, sizeof(push), args.tensor, args.offset));
  }
  return Status::ok();
}

void sparse_conv_reference(const SparseConvParams& p, std::span<const uint32_t> nbr, const float* in, const float* w,
                           const float* bias, const float* res, float* out) {
  // identity: nbr only gives the row count (its values are unused)
  const size_t rows = nbr.size() / p.volume;
  for (size_t o = 0; o < rows; ++o) {
    for (uint32_t c = 0; c < p.cout; ++c) {
      double acc = bias ? bias[c] : 0.0;
      for (uint32_t k = 0; k < p.volume; ++k) {
        const uint32_t src = p.identity ? uint32_t(o) : nbr[o * p.volume + k];
        if (src == kNoRow) continue;
        for (uint32_t i = 0; i < p.cin; ++i) acc += double(in[size_t(src) * p.cin + i]) * w[(size_t(k) * p.cin + i) * p.cout + c];
      }
      if (p.residual) acc += res[o * p.cout + c];
      out[o * p.cout + c] = activate(static_cast<float>(acc), p.act);
    }
  }
}

}  // namespace ep::ops
