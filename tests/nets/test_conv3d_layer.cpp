// A Conv3dLayer's weights are packed and uploaded in pieces (vk::GraphBuilder::PieceProducer):
// with an upload window far below a layer's packed kernel, the host stages at most one piece
// (the window, or one output block when a block is larger), a persistent source is read only
// the rows of one piece at a time, never a kernel whole, and the layer still matches the
// reference. Small shapes with many output blocks: 3x3x3 stride 1 (Winograd or direct),
// 3x3x3 stride 2 and the 2x2x2 transposed layer (implicit GEMM or direct), fp32 and halves.
#include <gtest/gtest.h>

#include <algorithm>
#include <ostream>
#include <string>
#include <tuple>
#include <vector>

#include "embodied/nets/conv3d_layer.h"
#include "embodied/ops/conv3d.h"
#include "embodied/ops/half.h"
#include "support/parity.h"
#include "support/vk_fixture.h"

namespace ep::nets {
namespace {

// Records how the kernel is read. Persistent, it is read when the graph uploads, as a model
// file is.
class RecordingSource : public MapTensorSource {
 public:
  explicit RecordingSource(bool persistent) : persistent_(persistent) {}
  bool persistent() const override { return persistent_; }
  Expected<HostTensor> get(std::string_view n) const override {
    if (n.ends_with(".weight")) ++whole_kernel_reads;
    return MapTensorSource::get(n);
  }
  Status read_range(std::string_view n, uint64_t first, std::span<float> out) const override {
    largest_range = std::max<uint64_t>(largest_range, out.size());
    return MapTensorSource::read_range(n, first, out);
  }
  mutable uint32_t whole_kernel_reads = 0;
  mutable uint64_t largest_range = 0;

 private:
  bool persistent_;
};

enum class Kind { kStride1, kStride2, kTransposed };
void PrintTo(Kind k, std::ostream* os) { *os << (k == Kind::kStride1 ? "stride1" : k == Kind::kStride2 ? "stride2" : "transposed"); }

ops::Conv3dShape layer_shape(Kind k) {
  constexpr uint32_t cin = 8, cout = 500, n = 4;  // 500: the last output block is partly padding
  if (k == Kind::kTransposed) return ops::conv_transpose3d_shape(cin, n, n, n, cout);
  ops::Conv3dShape s;
  s.cin = cin, s.x = n, s.y = n, s.z = n, s.cout = cout, s.kernel = 3, s.stride = k == Kind::kStride2 ? 2 : 1, s.pad = 1;
  return s;
}

// (layer kind, fp16 weights, Winograd where it applies, persistent source)
class PiecewiseUpload : public test::VkTest,
                        public ::testing::WithParamInterface<std::tuple<Kind, bool, bool, bool>> {};

TEST_P(PiecewiseUpload, StagesOnePieceAndMatchesTheReference) {
  const auto [kind, fp16, winograd, persistent] = GetParam();
  constexpr uint64_t kWindow = 4096;
  const ops::Conv3dShape s = layer_shape(kind);
  const uint64_t kernel = uint64_t(s.cin) * s.cout * s.taps();
  RecordingSource src(persistent);
  std::vector<float> w = test::random_floats(kernel, 7, -0.2f, 0.2f), b = test::random_floats(s.cout, 8, -0.1f, 0.1f);
  src.put("l.weight", s.transposed ? std::vector<uint64_t>{s.cin, s.cout, 2, 2, 2}
                                   : std::vector<uint64_t>{s.cout, s.cin, 3, 3, 3}, w);
  src.put("l.bias", {s.cout}, b);
  ops::Conv3dOptions opt;
  opt.act = ops::Activation::kRelu;
  opt.fp16_weights = fp16;
  opt.winograd = winograd;

  vk::GraphBuilder g(test::device(), test::kernels());
  g.set_upload_window_bytes(kWindow);
  WeightStore store;
  auto layer = load_conv3d_layer(g, store, src, "l", s, opt);
  ASSERT_TRUE(layer.has_value()) << layer.status().message();
  EXPECT_EQ(layer->winograd.has_value(), winograd && kind == Kind::kStride1);
  EXPECT_EQ(layer->gemm.has_value(), winograd && kind != Kind::kStride1);  // the strided and transposed GEMM forms
  const uint64_t cells = uint64_t(s.x) * s.y * s.z, out_cells = uint64_t(s.out_x()) * s.out_y() * s.out_z();
  const std::vector<float> input = test::random_floats(s.cin * cells, 9, 0.f, 1.f);
  std::vector<float> in4(ops::conv3d_input_bytes(s) / 4);
  ops::cxyz_to_c4(s.cin, cells, input.data(), in4.data());
  auto tin = g.tensor("input", in4.size() * 4, vk::MemoryCategory::kState, in4.data());
  auto tout = g.tensor("output", layer->output_bytes(), vk::MemoryCategory::kState);
  ASSERT_TRUE(layer->record(g, tin, tout).is_ok());
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();
  store.release();
  ASSERT_TRUE((*graph)->run(0).is_ok());

  // One piece on the host: the window, or one block where a block is larger; far below the
  // layer's packed kernel (several blocks).
  const uint64_t staged = (*graph)->footprint().init_staging_host_bytes;
  ASSERT_GE(layer->chunks.count[0], 4u) << "the shape must make several output blocks";
  EXPECT_GT(staged, 0u);
  EXPECT_LE(staged, std::max(kWindow, layer->chunks.block_bytes));
  EXPECT_LT(staged, layer->weight_bytes() / 4);
  if (persistent) {
    EXPECT_EQ(src.whole_kernel_reads, 0u) << "the kernel was read whole";
    EXPECT_GT(src.largest_range, 0u);
    EXPECT_LT(src.largest_range, kernel / 4) << "read in ranges larger than one piece's rows";
  }

  std::vector<float> out4(layer->output_bytes() / 4), got(s.cout * out_cells), want(s.cout * out_cells);
  ASSERT_TRUE((*graph)->download(tout, out4.data(), out4.size() * 4).is_ok());
  ops::c4_to_cxyz(s.cout, out_cells, out4.data(), got.data());
  const bool halves_seen = fp16 && !layer->winograd;  // the direct op reads the stored halves
  if (halves_seen) {
    for (float& x : w) x = ops::half_to_float(ops::float_to_half(x));
  }
  ops::conv3d_reference(s, opt, input.data(), w.data(), b.data(), nullptr, want.data());
  // fp32: sums of up to 216 terms; halves of the transformed Winograd weights: their rounding.
  const bool rounded = fp16 && layer->winograd;
  EXPECT_PARITY(got, want, rounded ? 1e-5 : 1e-10, rounded ? 2e-2 : 1e-4);
}

INSTANTIATE_TEST_SUITE_P(Nets, PiecewiseUpload,
                         ::testing::Combine(::testing::Values(Kind::kStride1, Kind::kStride2, Kind::kTransposed),
                                            ::testing::Bool(), ::testing::Bool(), ::testing::Bool()));

}  // namespace
}  // namespace ep::nets
