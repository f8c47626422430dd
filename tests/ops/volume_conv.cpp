#include "ops/volume_conv.h"

#include <gtest/gtest.h>

#include "embodied/ops/conv2d.h"
#include "embodied/ops/half.h"
#include "support/parity.h"
#include "support/vk_fixture.h"

namespace ep::test {

using ops::Conv3dChunks;
using ops::Conv3dShape;

Conv3dShape volume_shape(uint32_t cin, uint32_t x, uint32_t y, uint32_t z, uint32_t cout, uint32_t kernel,
                         uint32_t stride, uint32_t pad) {
  Conv3dShape s;
  s.cin = cin, s.x = x, s.y = y, s.z = z, s.cout = cout, s.kernel = kernel, s.stride = stride, s.pad = pad;
  return s;
}

std::vector<std::vector<float>> weight_chunks(std::span<const float> packed, const Conv3dChunks& chunks,
                                              uint64_t block_floats, bool fp16) {
  std::vector<std::vector<float>> out;
  for (size_t i = 0; i < chunks.size(); ++i) {
    const float* src = packed.data() + chunks.first[i] * block_floats;
    const uint64_t n = chunks.count[i] * block_floats;
    if (fp16) {
      std::vector<float> words(n / 2);
      ops::floats_to_halves(src, n, reinterpret_cast<uint16_t*>(words.data()));
      out.push_back(std::move(words));
    } else {
      out.emplace_back(src, src + n);
    }
  }
  return out;
}

VolumeRun run_volume_op(vk::Context& ctx, vk::KernelCache& kc, const Conv3dShape& s, std::span<const float> x,
                        std::span<const float> res, std::span<const float> packed_bias,
                        const std::vector<std::vector<float>>& weights, const RecordVolumeOp& record) {
  const uint64_t cells_in = uint64_t(s.x) * s.y * s.z;
  const uint64_t cells_out = uint64_t(s.out_x()) * s.out_y() * s.out_z();
  std::vector<float> x4(ops::conv3d_input_bytes(s) / 4), r4(ops::conv3d_output_bytes(s) / 4);
  ops::cxyz_to_c4(s.cin, cells_in, x.data(), x4.data());
  ops::cxyz_to_c4(s.cout, cells_out, res.data(), r4.data());

  VolumeRun r;
  vk::GraphBuilder g(ctx, kc);
  GuardedBuffer gx(g, "x", x4.size(), x4.data()), gb(g, "b", packed_bias.size(), packed_bias.data());
  GuardedBuffer gr(g, "res", r4.size(), r4.data()), go(g, "out", r4.size());
  std::vector<GuardedBuffer> gw;
  std::vector<vk::View> wv;
  for (const std::vector<float>& d : weights) gw.emplace_back(g, "w", d.size(), d.data());
  for (const GuardedBuffer& b : gw) wv.push_back(b.view());
  EXPECT_TRUE(record(g, gx.view(), wv, gb.view(), gr.view(), go.view()).is_ok());
  auto graph = g.build();
  EXPECT_TRUE(graph.has_value()) << graph.status().message();
  if (!graph) return r;
  EXPECT_TRUE((*graph)->run(0).is_ok());
  r.dispatches = (*graph)->footprint().dispatches;
  const std::vector<float> got4 = go.read(**graph);
  r.got.resize(cells_out * s.cout);
  ops::c4_to_cxyz(s.cout, cells_out, got4.data(), r.got.data());
  for (uint32_t o = s.cout; o < ops::c4(s.cout) * 4; ++o)
    for (uint64_t p = 0; p < cells_out; ++p) EXPECT_EQ(got4[((o / 4) * cells_out + p) * 4 + o % 4], 0.f);
  r.guards = go.guards_intact(**graph);
  for (const GuardedBuffer& b : gw) r.guards = r.guards && b.guards_intact(**graph);
  return r;
}

PlannedRun run_planned_case(vk::Context& ctx, vk::KernelCache& kc, const PlannedForm& form, const PlannedCase& c) {
  const Conv3dShape& s = c.s;
  const uint64_t cells_in = uint64_t(s.x) * s.y * s.z, cells = uint64_t(s.out_x()) * s.out_y() * s.out_z();
  auto x = random_floats(cells_in * s.cin, form.seed);
  auto w = random_floats(uint64_t(s.cout) * s.cin * s.taps(), form.seed + 1, -0.5f, 0.5f);
  auto b = random_floats(s.cout, form.seed + 2);
  auto res = random_floats(cells * s.cout, form.seed + 3);
  PlannedRun r;
  auto plan = form.plan(ctx.limits(), ctx.features(), s, c.fp16, c.tile);
  EXPECT_TRUE(plan.has_value()) << plan.status().message();
  if (!plan) return r;
  r.plan = *plan;
  std::vector<float> pw(plan->packed_floats()), pb(plan->packed_bias_floats());
  EXPECT_TRUE(form.pack(*plan, w.data(), 0, plan->blocks, pw).is_ok());
  EXPECT_TRUE(ops::pack_winograd3d_bias(*plan, b.data(), pb).is_ok());
  for (size_t i = 0; i < plan->chunks.size(); ++i) {  // a chunk packed alone is its span of the whole
    std::vector<float> chunk(plan->chunks.count[i] * plan->block_floats());
    EXPECT_TRUE(form.pack(*plan, w.data(), plan->chunks.first[i], plan->chunks.count[i], chunk).is_ok());
    EXPECT_TRUE(std::equal(chunk.begin(), chunk.end(), pw.begin() + plan->chunks.first[i] * plan->block_floats()));
  }
  std::vector<float> wd = w;  // the weights the direct reference sees
  if (c.fp16) {               // the form's reference sees the weights the device stores
    for (float& v : pw) v = ops::half_to_float(ops::float_to_half(v));
    if (form.packs_kernel_values) {
      for (float& v : wd) v = ops::half_to_float(ops::float_to_half(v));
    }
  }
  ops::Conv3dOptions opt;
  opt.act = c.act;
  opt.residual = c.residual;
  r.want.resize(cells * s.cout);
  r.direct.resize(cells * s.cout);
  form.reference(*plan, opt, x.data(), pw, pb, res.data(), r.want.data());
  ops::conv3d_reference(s, opt, x.data(), wd.data(), b.data(), res.data(), r.direct.data());
  const ops::Winograd3dPlan& pl = r.plan;
  auto record = [&](vk::GraphBuilder& g, vk::View gx, std::span<const vk::View> wv, vk::View gb, vk::View gr,
                    vk::View go) { return form.record(g, pl, opt, gx, wv, gb, gr, go); };
  const auto weights = weight_chunks(pw, plan->chunks, plan->block_floats(), c.fp16);
  static_cast<VolumeRun&>(r) = run_volume_op(ctx, kc, s, x, res, pb, weights, record);
  return r;
}

void expect_every_tile_matches(const PlannedForm& form, std::span<const ops::Winograd3dTile> tiles,
                               const ops::Conv3dShape& s) {
  for (ops::Winograd3dTile t : tiles) {
    const PlannedCase c{s, ops::Activation::kRelu, ops::Residual::kNone, false, t};
    PlannedRun r = run_planned_case(device(), kernels(), form, c);
    EXPECT_EQ(r.plan.tile.nt, t.nt);
    EXPECT_EQ(r.plan.tile.mo, t.mo);
    EXPECT_PARITY(r.got, r.want, 1e-10, 1e-4) << "tile nt" << t.nt << " mo" << t.mo;
    EXPECT_TRUE(r.guards);
  }
}

PlanDevice lavapipe_plan_device() {
  PlanDevice d;
  d.limits.max_storage_buffer_range = 128u << 20;
  d.limits.max_texel_buffer_elements = 128u << 20;
  d.limits.max_allocation_bytes = 2ull << 30;
  d.features.subgroup_shuffle = true;
  d.features.subgroup_size = 8;
  d.features.texel_rgba32f = d.features.texel_rgba32ui = true;
  return d;
}

}  // namespace ep::test
