#include "embodied/ops/winograd3d.h"

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstring>

#include "embodied/ops/conv2d.h"

namespace ep::ops {
namespace {

constexpr uint32_t kLocalSize = 64, kPoints = 64;

struct InputPush {
  uint32_t xi, yi, zi, tx, ty, tz, tpad, c_first, c_count, cc;
};
struct OutputPush {
  uint32_t xo, yo, zo, tx, ty, tz, tpad, c4out, occ;
};

// The GEMM tiles built (shaders/winograd3d.shaders.cmake).
constexpr Winograd3dTile kBuilt[] = {{2, 4}, {1, 8}, {2, 2}, {1, 4}, {4, 2}};

bool has_variant(Winograd3dTile t) {
  return std::any_of(std::begin(kBuilt), std::end(kBuilt), [&](Winograd3dTile v) { return v.nt == t.nt && v.mo == t.mo; });
}

uint32_t round_up(uint32_t n, uint32_t m) { return (n + m - 1) / m * m; }

// F(2, 3): G (4 x 3) on a kernel row, B^T (4 x 4) on an input row, A^T (2 x 4) on a product row.
constexpr double kG[4][3] = {{1, 0, 0}, {0.5, 0.5, 0.5}, {0.5, -0.5, 0.5}, {0, 0, 1}};
constexpr double kBt[4][4] = {{1, 0, -1, 0}, {0, 1, 1, 0}, {0, -1, 1, 0}, {0, 1, 0, -1}};
constexpr double kAt[2][4] = {{1, 1, 1, 0}, {0, 1, -1, -1}};

// U = G g G^T along each axis: 27 kernel taps [kx][ky][kz] -> 64 points [a][b][c].
void transform_kernel(const float* g, double* u) {
  double t1[4][3][3], t2[4][4][3];
  for (int a = 0; a < 4; ++a)
    for (int y = 0; y < 3; ++y)
      for (int z = 0; z < 3; ++z) {
        double s = 0;
        for (int x = 0; x < 3; ++x) s += kG[a][x] * g[(x * 3 + y) * 3 + z];
        t1[a][y][z] = s;
      }
  for (int a = 0; a < 4; ++a)
    for (int b = 0; b < 4; ++b)
      for (int z = 0; z < 3; ++z) {
        double s = 0;
        for (int y = 0; y < 3; ++y) s += kG[b][y] * t1[a][y][z];
        t2[a][b][z] = s;
      }
  for (int a = 0; a < 4; ++a)
    for (int b = 0; b < 4; ++b)
      for (int c = 0; c < 4; ++c) {
        double s = 0;
        for (int z = 0; z < 3; ++z) s += kG[c][z] * t2[a][b][z];
        u[(a * 4 + b) * 4 + c] = s;
      }
}

uint64_t packed_index(const Winograd3dPlan& p, uint32_t point, uint32_t oc, uint32_t ic) {
  const uint32_t mo = p.tile.mo, oc4 = oc / 4, block = oc4 / mo, j = oc4 % mo;
  const uint32_t c = ic / 4, ci = ic % 4, c4in = c4(p.shape.cin);
  return (((((uint64_t(block) * kPoints + point) * c4in + c) * 4 + ci) * mo + j) * 4) + oc % 4;
}

}  // namespace

std::span<const Winograd3dTile> winograd3d_tiles() { return kBuilt; }

bool winograd3d_shape(const Conv3dShape& s) {
  return !s.transposed && s.kernel == 3 && s.stride == 1 && s.pad == 1 && s.cin && s.cout && s.x && s.y && s.z;
}

Winograd3dTile winograd3d_tile(const Conv3dShape& s, Winograd3dTile requested) {
  if (requested.nt && requested.mo) return requested;
  // From bench_conv3d on lavapipe: 2 tiles x 4 output vec4s per lane; one tile x 8 where the
  // coarse levels' few tiles would leave a 128-tile workgroup's lanes idle.
  const uint64_t tiles = uint64_t((s.x + 1) / 2) * ((s.y + 1) / 2) * ((s.z + 1) / 2);
  auto used = [&](uint64_t per_group) { return double(tiles) / double((tiles + per_group - 1) / per_group * per_group); };
  return used(64) > 1.1 * used(128) ? Winograd3dTile{1, 8} : Winograd3dTile{2, 4};
}

uint64_t Winograd3dPlan::weight_bytes() const {
  uint64_t b = packed_bias_floats() * 4;
  for (size_t i = 0; i < chunks.size(); ++i) b += chunks.bytes(i);
  return b;
}

Expected<Winograd3dPlan> plan_winograd3d(const vk::DeviceLimits& lim, const vk::DeviceFeatures& f, const Conv3dShape& s,
                                         bool fp16, Winograd3dTile requested) {
  auto refuse = [](const char* why) { return Status::error(StatusCode::kUnsupported, "winograd3d: %s", why); };
  if (!winograd3d_shape(s)) return refuse("only stride-1, padding-1 3x3x3 convolutions");
  if (!f.subgroup_shuffle || f.subgroup_size == 0 || kLocalSize % f.subgroup_size) return refuse("no subgroup shuffles");
  if (!f.texel_rgba32f || (fp16 && !f.texel_rgba32ui)) return refuse("no texel buffers of the formats it reads");
  Winograd3dPlan p;
  p.shape = s;
  p.fp16_weights = fp16;
  p.tile = winograd3d_tile(s, requested);
  if (!has_variant(p.tile)) return refuse("no such GEMM tile variant");
  p.tx = (s.x + 1) / 2, p.ty = (s.y + 1) / 2, p.tz = (s.z + 1) / 2;
  p.tiles = p.tx * p.ty * p.tz;
  p.k4 = c4(s.cin);
  const uint64_t texel_bytes = lim.max_texel_buffer_elements * 16, store = lim.max_storage_buffer_range;
  if (conv3d_input_bytes(s) > texel_bytes || conv3d_output_bytes(s) > store) return refuse("the volumes exceed one binding");
  EP_RETURN_IF_ERROR(split_winograd3d_gemm(lim, p, texel_bytes));
  return p;
}

Status split_winograd3d_gemm(const vk::DeviceLimits& lim, Winograd3dPlan& p, uint64_t max_weight_chunk_bytes) {
  auto refuse = [](const char* why) { return Status::error(StatusCode::kUnsupported, "winograd3d: %s", why); };
  p.tpad = round_up(p.tiles, 16);
  const uint64_t texel_bytes = lim.max_texel_buffer_elements * 16, store = lim.max_storage_buffer_range;
  // V: chunks of input vec4s, each within one storage binding (the input transform writes it).
  const uint64_t v_per_c = uint64_t(p.shared_v ? 1 : p.points) * p.tpad * 16;
  if (v_per_c > store) return refuse("one channel's transformed input exceeds a binding");
  p.c_chunks = static_cast<uint32_t>((p.k4 + store / v_per_c - 1) / (store / v_per_c));
  p.cc = (p.k4 + p.c_chunks - 1) / p.c_chunks;
  p.c_chunks = (p.k4 + p.cc - 1) / p.cc;
  // M and U: chunks of output blocks, M's within a storage binding, U's within a texel view and
  // an allocation.
  p.blocks = (c4(p.shape.cout) + p.tile.mo - 1) / p.tile.mo;
  p.chunks = {};
  p.chunks.block_bytes = p.block_floats() * (p.fp16_weights ? 2 : 4);
  const uint64_t m_per_block = uint64_t(p.points) * p.tile.mo * p.tpad * 16;
  uint64_t per = std::min(store / m_per_block, std::min(texel_bytes, max_weight_chunk_bytes) / p.chunks.block_bytes);
  if (lim.max_allocation_bytes) per = std::min(per, lim.max_allocation_bytes / p.chunks.block_bytes);
  if (per == 0) return refuse("one output block exceeds a binding");
  const uint32_t n = static_cast<uint32_t>((p.blocks + per - 1) / per), each = (p.blocks + n - 1) / n;
  for (uint32_t first = 0; first < p.blocks; first += each) {
    p.chunks.first.push_back(first);
    p.chunks.count.push_back(std::min(each, p.blocks - first));
  }
  p.occ = each * p.tile.mo;
  if (p.v_bytes() > texel_bytes || p.m_bytes() > texel_bytes) return refuse("the transformed volumes exceed a texel view");
  return Status::ok();
}

std::pair<uint32_t, uint32_t> winograd3d_block_channels(const Winograd3dPlan& p, uint32_t first_block,
                                                        uint32_t block_count) {
  const uint32_t per = p.tile.mo * 4;
  return {std::min(p.shape.cout, first_block * per), std::min(p.shape.cout, (first_block + block_count) * per)};
}

Status pack_winograd3d_weight_rows(const Winograd3dPlan& p, const float* rows, uint32_t first_block,
                                   uint32_t block_count, std::span<float> pw) {
  if (uint64_t(first_block) + block_count > p.blocks || pw.size() != block_count * p.block_floats()) {
    return Status(StatusCode::kInvalidArgument, "winograd3d: packed weight buffer has the wrong size");
  }
  std::memset(pw.data(), 0, pw.size_bytes());
  const Conv3dShape& s = p.shape;
  const uint64_t skip = first_block * p.block_floats();
  const auto [o_begin, o_end] = winograd3d_block_channels(p, first_block, block_count);
  double u[kPoints];
  for (uint32_t o = o_begin; o < o_end; ++o) {
    for (uint32_t i = 0; i < s.cin; ++i) {
      transform_kernel(rows + (uint64_t(o - o_begin) * s.cin + i) * 27, u);
      for (uint32_t point = 0; point < kPoints; ++point) pw[packed_index(p, point, o, i) - skip] = static_cast<float>(u[point]);
    }
  }
  return Status::ok();
}

Status pack_winograd3d_weights(const Winograd3dPlan& p, const float* wt, uint32_t first_block, uint32_t block_count,
                               std::span<float> pw) {
  const uint64_t o_begin = winograd3d_block_channels(p, first_block, block_count).first;
  return pack_winograd3d_weight_rows(p, wt + o_begin * p.shape.cin * 27, first_block, block_count, pw);
}

Status pack_winograd3d_bias(const Winograd3dPlan& p, const float* bias, std::span<float> pb) {
  if (pb.size() != p.packed_bias_floats()) return Status(StatusCode::kInvalidArgument, "winograd3d: packed bias has the wrong size");
  std::memset(pb.data(), 0, pb.size_bytes());
  for (uint32_t o = 0; bias && o < p.shape.cout; ++o) pb[o] = bias[o];
  return Status::ok();
}

Status record_winograd3d_input(vk::GraphBuilder& g, const Winograd3dPlan& p, vk::View input, vk::View v) {
  const Conv3dShape& s = p.shape;
  const uint32_t c4in = c4(s.cin);
  const uint64_t v_chunk = uint64_t(kPoints) * p.cc * p.tpad * 16;
  for (uint32_t c0 = 0, i = 0; c0 < c4in; c0 += p.cc, ++i) {
    const uint32_t count = std::min(p.cc, c4in - c0);
    const InputPush push{s.x, s.y, s.z, p.tx, p.ty, p.tz, p.tpad, c0, count, p.cc};
    const vk::Arg args[] = {vk::in(input, conv3d_input_bytes(s)), vk::out(v.at(i * v_chunk), v_chunk)};
    EP_RETURN_IF_ERROR(g.dispatch("winograd3d_input", {}, args, &push, sizeof(push),
                                  {vk::div_up(uint64_t(count) * p.tiles, kLocalSize), 1, 1}));
  }
  return Status::ok();
}

Status record_winograd3d_gemm(vk::GraphBuilder& g, const Winograd3dPlan& p, vk::View v,
                              std::span<const vk::View> weights, vk::View m, std::string_view kernel_suffix) {
  if (weights.size() != p.chunks.size() || p.chunks.size() == 0) {
    return Status(StatusCode::kInvalidArgument, "winograd3d: one weight view per chunk");
  }
  char gemm[64];
  std::snprintf(gemm, sizeof(gemm), "winograd3d_gemm_nt%u_mo%u%s%.*s", p.tile.nt, p.tile.mo, p.fp16_weights ? "_f16w" : "",
                int(kernel_suffix.size()), kernel_suffix.data());
  const uint32_t tile_groups = vk::div_up(p.tiles, uint64_t(kLocalSize) * p.tile.nt);
  const Winograd3dGemmPush push{p.k4, p.cc, p.tpad, p.tiles, p.occ, p.points, 0};
  for (size_t i = 0; i < p.chunks.size(); ++i) {
    const vk::Arg args[] = {vk::in(v, p.v_bytes()), vk::in(weights[i], p.chunks.bytes(i)),
                            vk::out(m.at(i * p.m_chunk_bytes()), p.m_chunk_bytes())};
    EP_RETURN_IF_ERROR(g.dispatch(gemm, vk::SpecConstants{g.context().features().subgroup_size}, args, &push,
                                  sizeof(push), {p.chunks.count[i], tile_groups, p.points}));
  }
  return Status::ok();
}

Status record_winograd3d_output(vk::GraphBuilder& g, const Winograd3dPlan& p, const Conv3dOptions& opt, vk::View m,
                                vk::View bias, vk::View residual, vk::View output) {
  const Conv3dShape& s = p.shape;
  if (opt.residual != Residual::kNone && !residual.valid()) {
    return Status(StatusCode::kInvalidArgument, "winograd3d: residual add without a residual");
  }
  const uint32_t c4out = c4(s.cout);
  const uint64_t out_bytes = conv3d_output_bytes(s), bias_bytes = p.packed_bias_floats() * 4;
  const OutputPush push{s.x, s.y, s.z, p.tx, p.ty, p.tz, p.tpad, c4out, p.occ};
  const vk::Arg args[] = {vk::in(m, p.m_bytes()), vk::in(bias, bias_bytes),
                          opt.residual != Residual::kNone ? vk::in(residual, out_bytes) : vk::in(bias, bias_bytes),
                          vk::out(output, out_bytes)};
  const vk::SpecConstants spec{static_cast<uint32_t>(opt.act), static_cast<uint32_t>(opt.residual)};
  return g.dispatch("winograd3d_output", spec, args, &push, sizeof(push),
                    {vk::div_up(uint64_t(c4out) * p.tiles, kLocalSize), 1, 1});
}

Status record_winograd3d(vk::GraphBuilder& g, const Winograd3dPlan& p, const Conv3dOptions& opt, vk::View input,
                         std::span<const vk::View> weights, vk::View bias, vk::View residual, vk::View output) {
  if (opt.residual != Residual::kNone && !residual.valid()) {
    return Status(StatusCode::kInvalidArgument, "winograd3d: residual add without a residual");
  }
  if (weights.size() != p.chunks.size() || p.chunks.size() == 0) {
    return Status(StatusCode::kInvalidArgument, "winograd3d: one weight view per chunk");
  }
  const vk::View v = g.tensor("winograd3d input transform", p.v_bytes(), vk::MemoryCategory::kActivations);
  const vk::View m = g.tensor("winograd3d products", p.m_bytes(), vk::MemoryCategory::kActivations);
  EP_RETURN_IF_ERROR(record_winograd3d_input(g, p, input, v));
  EP_RETURN_IF_ERROR(record_winograd3d_gemm(g, p, v, weights, m));
  return record_winograd3d_output(g, p, opt, m, bias, residual, output);
}

void winograd3d_reference(const Winograd3dPlan& p, const Conv3dOptions& opt, const float* in,
                          std::span<const float> pw, std::span<const float> pb, const float* res, float* out) {
  const Conv3dShape& s = p.shape;
  const uint64_t cells = uint64_t(s.x) * s.y * s.z;
  std::vector<double> v(uint64_t(s.cin) * kPoints), mp(kPoints);
  for (uint32_t tx = 0; tx < p.tx; ++tx) {
    for (uint32_t ty = 0; ty < p.ty; ++ty) {
      for (uint32_t tz = 0; tz < p.tz; ++tz) {
        // V = B^T d B along each axis, per input channel.
        for (uint32_t i = 0; i < s.cin; ++i) {
          double d[4][4][4];
          for (int a = 0; a < 4; ++a)
            for (int b = 0; b < 4; ++b)
              for (int c = 0; c < 4; ++c) {
                const int x = int(2 * tx) - 1 + a, y = int(2 * ty) - 1 + b, z = int(2 * tz) - 1 + c;
                const bool ok = x >= 0 && x < int(s.x) && y >= 0 && y < int(s.y) && z >= 0 && z < int(s.z);
                d[a][b][c] = ok ? in[i * cells + (uint64_t(x) * s.y + y) * s.z + z] : 0.0;
              }
          for (int a = 0; a < 4; ++a)
            for (int b = 0; b < 4; ++b)
              for (int c = 0; c < 4; ++c) {
                double acc = 0;
                for (int x = 0; x < 4; ++x)
                  for (int y = 0; y < 4; ++y)
                    for (int z = 0; z < 4; ++z) acc += kBt[a][x] * kBt[b][y] * kBt[c][z] * d[x][y][z];
                v[uint64_t(i) * kPoints + (a * 4 + b) * 4 + c] = acc;
              }
        }
        for (uint32_t o = 0; o < s.cout; ++o) {
          for (uint32_t point = 0; point < kPoints; ++point) {
            double acc = 0;
            for (uint32_t i = 0; i < s.cin; ++i) acc += double(pw[packed_index(p, point, o, i)]) * v[uint64_t(i) * kPoints + point];
            mp[point] = acc;
          }
          for (int a = 0; a < 2; ++a)
            for (int b = 0; b < 2; ++b)
              for (int c = 0; c < 2; ++c) {
                const uint32_t x = 2 * tx + a, y = 2 * ty + b, z = 2 * tz + c;
                if (x >= s.x || y >= s.y || z >= s.z) continue;
                double acc = pb[o];
                for (int i = 0; i < 4; ++i)
                  for (int j = 0; j < 4; ++j)
                    for (int k = 0; k < 4; ++k) acc += kAt[a][i] * kAt[b][j] * kAt[c][k] * mp[(i * 4 + j) * 4 + k];
                const uint64_t oi = o * cells + (uint64_t(x) * s.y + y) * s.z + z;
                if (opt.residual == Residual::kBeforeActivation) acc += res[oi];
                float r = activate(static_cast<float>(acc), opt.act);
                if (opt.residual == Residual::kAfterActivation) r += res[oi];
                out[oi] = r;
              }
        }
      }
    }
  }
}

}  // namespace ep::ops
