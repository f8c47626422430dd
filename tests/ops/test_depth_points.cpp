#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "embodied/core/alloc_stats.h"
#include "embodied/io/npy.h"
#include "embodied/ops/depth_points.h"
#include "embodied/ops/prefix_scan.h"
#include "embodied/ops/voxel_hash.h"
#include "support/parity.h"
#include "support/vk_fixture.h"

namespace ep::ops {
namespace {

namespace fs = std::filesystem;

// Counter words: 0 and 4 are guards the op must not touch.
constexpr uint32_t kChunks = 1, kValid = 2, kPoints = 3, kCountWords = 5;
constexpr uint32_t kCountGuard = 0xC0FFEE00u;
constexpr DepthPointsCounters kCounters{kChunks, kValid, kPoints};

// The redkitchen axis alignment as NOTES.md 1.2 prints it.
constexpr std::array<double, 16> kRedkitchenAlign = {
    0.999863, 0.013996, -0.008875, 0.342811, 0.013996, -0.426402, 0.904426, -0.256437,
    0.008875, -0.904426, -0.426539, 1.502391, 0, 0, 0, 1};

// Float32 variant: the same formula in float32 (GLSL division within 2.5 ulp, M rounded to
// float32). Measured on lavapipe: max 9.5e-7 m (one float32 ulp at 8..16 m), nmse ~3e-15, for
// points within ~11 m. Stated tolerance:
constexpr double kF32AbsTol = 4e-6;   // metres
constexpr double kF32NmseTol = 1e-12;

std::string source_dir() {
  const char* s = std::getenv("EP_SOURCE_DIR");
  return s ? s : "";
}

std::string python() {
  const char* p = std::getenv("EP_PYTHON");
  return p ? p : "/usr/bin/python3";
}

std::array<double, 16> random_pose(std::mt19937& rng) {
  std::normal_distribution<double> g;
  double q[4] = {g(rng), g(rng), g(rng), g(rng)};
  const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  for (double& v : q) v /= n;
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  std::uniform_real_distribution<double> t(-3, 3);
  return {1 - 2 * (y * y + z * z), 2 * (x * y - z * w),     2 * (x * z + y * w),     t(rng),
          2 * (x * y + z * w),     1 - 2 * (x * x + z * z), 2 * (y * z - x * w),     t(rng),
          2 * (x * z - y * w),     2 * (y * z + x * w),     1 - 2 * (x * x + y * y), t(rng),
          0,                       0,                       0,                       1};
}

DepthFrame frame_for(uint32_t w, uint32_t h, uint32_t budget, std::mt19937& rng) {
  DepthFrame f;
  f.width = w;
  f.height = h;
  f.fx = 585.0;
  f.fy = 583.25;
  f.cx = w * 0.5 - 0.5;
  f.cy = h * 0.5 + 0.125;
  f.world_from_camera = world_from_camera(kRedkitchenAlign, random_pose(rng));
  f.depth_shift = 1000;
  f.invalid_raw = 65535;
  f.budget = budget;
  return f;
}

// Depth with holes (0), 7-Scenes' 65535 marker, and values from 0.2 m to 8 m.
std::vector<uint16_t> random_depth(uint32_t w, uint32_t h, std::mt19937& rng) {
  std::uniform_int_distribution<int> kind(0, 19), raw(200, 8000);
  std::vector<uint16_t> d(size_t(w) * h);
  for (auto& v : d) {
    const int k = kind(rng);
    v = k < 3 ? 0 : k == 3 ? 65535 : static_cast<uint16_t>(raw(rng));
  }
  return d;
}

struct Harness {
  DepthPointsConfig cfg;
  vk::TensorId depth = vk::kNoTensor, params = vk::kNoTensor, counts = vk::kNoTensor;
  test::GuardedBuffer points;
  std::unique_ptr<vk::Graph> graph;

  Status run(const DepthFrame& f, const std::vector<uint16_t>& pixels) {
    DepthPointsParamBlock block;
    EP_RETURN_IF_ERROR(encode_depth_frame(cfg, f, &block));
    // Past the frame's pixels the tensor holds valid-looking depth: the op must not read it.
    std::vector<uint16_t> padded(depth_points_depth_bytes(cfg) / 2, 1234);
    if (pixels.size() > padded.size()) return Status(StatusCode::kInvalidArgument, "frame over the capacity");
    std::copy(pixels.begin(), pixels.end(), padded.begin());
    EP_RETURN_IF_ERROR(graph->write(depth, padded.data(), padded.size() * 2));
    EP_RETURN_IF_ERROR(graph->write(params, &block, sizeof(block)));
    return graph->run(0);
  }
  std::vector<uint32_t> read_counts() {
    std::vector<uint32_t> c(kCountWords);
    EXPECT_TRUE(graph->download(counts, c.data(), kCountWords * 4).is_ok());
    EXPECT_EQ(c[0], kCountGuard);
    EXPECT_EQ(c[4], kCountGuard);
    return c;
  }
  std::vector<float> read_points(uint32_t n) {
    std::vector<float> all = points.read(*graph);
    all.resize(size_t(n) * 4);
    return all;
  }
};

std::unique_ptr<Harness> build(const DepthPointsConfig& cfg) {
  auto h = std::make_unique<Harness>();
  h->cfg = cfg;
  vk::GraphBuilder g(test::device(), test::kernels());
  h->depth = g.tensor("depth", depth_points_depth_bytes(cfg), vk::MemoryCategory::kStaging);
  h->params = g.tensor("depth params", depth_points_param_bytes(), vk::MemoryCategory::kStaging);
  const std::vector<uint32_t> counts(kCountWords, kCountGuard);
  h->counts = g.tensor("counts", kCountWords * 4, vk::MemoryCategory::kState, counts.data());
  h->points = test::GuardedBuffer(g, "points", size_t(cfg.point_capacity) * 4);
  DepthPointsScratch s;
  s.chunk_counts = g.tensor("chunk counts", DepthPointsScratch::chunk_bytes(cfg), vk::MemoryCategory::kActivations);
  s.prefix = g.tensor("prefix", DepthPointsScratch::chunk_bytes(cfg), vk::MemoryCategory::kActivations);
  s.scan_blocks = g.tensor("scan blocks", DepthPointsScratch::scan_block_bytes(cfg), vk::MemoryCategory::kActivations);
  Status st = record_depth_points(g, cfg, h->depth, h->params, s, h->points.view(), h->counts, kCounters);
  EXPECT_TRUE(st.is_ok()) << st.message();
  if (!st.is_ok()) return nullptr;
  auto built = g.build();
  EXPECT_TRUE(built.has_value()) << built.status().message();
  if (!built) return nullptr;
  h->graph = std::move(built).value();
  return h;
}

::testing::AssertionResult bits_equal(const std::vector<float>& got, const std::vector<float>& want) {
  if (got.size() != want.size()) return ::testing::AssertionFailure() << got.size() << " vs " << want.size() << " floats";
  size_t differing = 0, first = 0;
  for (size_t i = 0; i < got.size(); ++i) {
    if (std::memcmp(&got[i], &want[i], 4) != 0 && differing++ == 0) first = i;
  }
  if (differing == 0) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << differing << " of " << got.size() << " floats differ; first at point "
                                       << first / 4 << " component " << first % 4 << ": " << got[first] << " vs "
                                       << want[first];
}

// Device result of one frame against the CPU reference: counters, points (bit-exact or within
// the float32 tolerance), guards.
void expect_matches_reference(Harness& h, const DepthFrame& f, const std::vector<uint16_t>& depth, const char* what) {
  std::vector<float> want;
  const uint32_t n = depth_points_reference(f, depth.data(), &want);
  const uint32_t m = uint32_t(want.size() / 4);
  ASSERT_TRUE(h.run(f, depth).is_ok()) << what;
  const auto c = h.read_counts();
  EXPECT_EQ(c[kChunks], (f.width * f.height + 15) / 16) << what;
  EXPECT_EQ(c[kValid], n) << what;
  ASSERT_EQ(c[kPoints], m) << what;
  EXPECT_EQ(m, std::min(n, f.budget)) << what;
  const auto got = h.read_points(m);
  if (depth_points_bit_exact(test::device(), h.cfg)) {
    EXPECT_TRUE(bits_equal(got, want)) << what;
  } else {
    EXPECT_PARITY(got, want, kF32NmseTol, kF32AbsTol) << what;
    for (uint32_t i = 0; i < m; ++i) ASSERT_EQ(got[i * 4 + 3], 0.f) << what;
  }
  EXPECT_TRUE(h.points.guards_intact(*h.graph)) << what;
}

struct RandomCase {
  uint32_t max_w, max_h, w, h, point_capacity, budget;
  DepthPointsVariant variant;
  bool int64_index;
};

class DepthPointsParity : public test::VkTest, public ::testing::WithParamInterface<RandomCase> {};

TEST_P(DepthPointsParity, RandomFramesMatchTheReference) {
  const RandomCase rc = GetParam();
  DepthPointsConfig cfg{rc.max_w, rc.max_h, rc.point_capacity, rc.variant, rc.int64_index};
  if (rc.variant == DepthPointsVariant::kExactF64 && !test::device().features().float64) GTEST_SKIP() << "no float64";
  auto h = build(cfg);
  ASSERT_TRUE(h);
  std::mt19937 rng(rc.w * 1000 + rc.h + rc.budget);
  for (int frame = 0; frame < 3; ++frame) {
    const DepthFrame f = frame_for(rc.w, rc.h, rc.budget, rng);
    const auto depth = random_depth(rc.w, rc.h, rng);
    expect_matches_reference(*h, f, depth, ("frame " + std::to_string(frame)).c_str());
  }
}

constexpr auto kExact = DepthPointsVariant::kExactF64;
constexpr auto kF32 = DepthPointsVariant::kFloat32;
INSTANTIATE_TEST_SUITE_P(
    Ops, DepthPointsParity,
    ::testing::Values(RandomCase{640, 480, 640, 480, 10000, 10000, kExact, true},     // n > budget
                      RandomCase{640, 480, 640, 480, 10000, 10000, kExact, false},    // 32-bit indices
                      RandomCase{640, 480, 640, 480, 307200, 307200, kExact, true},   // every valid pixel
                      RandomCase{640, 480, 37, 23, 1000, 1000, kExact, true},         // small frame, n < budget
                      RandomCase{101, 7, 101, 7, 707, 300, kExact, false},            // odd width, odd pixel count
                      RandomCase{64, 48, 1, 1, 4, 4, kExact, true},                   // one pixel
                      RandomCase{640, 480, 640, 480, 10000, 10000, kF32, true},       // float32 fallback
                      RandomCase{640, 480, 333, 111, 50000, 50000, kF32, false}));

// A frame with exactly n valid pixels at random places.
std::vector<uint16_t> depth_with_valid(uint32_t w, uint32_t h, uint32_t n, std::mt19937& rng) {
  std::vector<uint16_t> d(size_t(w) * h, 0);
  std::vector<uint32_t> order(d.size());
  for (uint32_t i = 0; i < order.size(); ++i) order[i] = i;
  std::shuffle(order.begin(), order.end(), rng);
  std::uniform_int_distribution<int> raw(300, 6000);
  for (uint32_t i = 0; i < n; ++i) d[order[i]] = static_cast<uint16_t>(raw(rng));
  return d;
}

class DepthPointsBudget : public test::VkTest, public ::testing::WithParamInterface<bool> {};

TEST_P(DepthPointsBudget, StrideSampleForEveryBudgetAroundTheValidCount) {
  if (!test::device().features().float64) GTEST_SKIP() << "no float64";
  const uint32_t w = 40, h = 30, n = 500;
  DepthPointsConfig cfg{w, h, 1200, kExact, GetParam()};
  auto hr = build(cfg);
  ASSERT_TRUE(hr);
  std::mt19937 rng(17);
  const auto depth = depth_with_valid(w, h, n, rng);
  DepthFrame f = frame_for(w, h, 7, rng);
  // Fresh buffer, budget 7 < n: exactly 7 rows written, the rest untouched.
  expect_matches_reference(*hr, f, depth, "budget 7");
  const auto all = hr->points.read(*hr->graph);
  uint32_t sentinel;
  std::memcpy(&sentinel, &all[7 * 4], 4);
  EXPECT_EQ(sentinel, test::GuardedBuffer::kSentinel);
  for (size_t i = 7 * 4; i < all.size(); ++i) ASSERT_EQ(std::memcmp(&all[i], &sentinel, 4), 0) << "wrote float " << i;
  // n > budget, n = budget, n < budget, and every budget from 0 to n + 20.
  for (uint32_t b = 0; b <= n + 20; ++b) {
    f.budget = b;
    expect_matches_reference(*hr, f, depth, ("budget " + std::to_string(b)).c_str());
    if (HasFailure()) break;
  }
  for (uint32_t b : {1000u, 1200u}) {
    f.budget = b;
    expect_matches_reference(*hr, f, depth, ("budget " + std::to_string(b)).c_str());
  }
}

INSTANTIATE_TEST_SUITE_P(Ops, DepthPointsBudget, ::testing::Values(true, false),
                         [](const auto& info) { return info.param ? "Int64Index" : "Int32Index"; });

TEST(DepthPointsSample, StrideSampleReferenceIsNotesTwoTwo) {
  std::vector<uint32_t> idx;
  stride_sample_reference(5, 5, &idx);
  EXPECT_EQ(idx, (std::vector<uint32_t>{0, 1, 2, 3, 4}));
  stride_sample_reference(3, 10, &idx);
  EXPECT_EQ(idx, (std::vector<uint32_t>{0, 1, 2}));
  stride_sample_reference(10, 4, &idx);  // (i * 10) div 4
  EXPECT_EQ(idx, (std::vector<uint32_t>{0, 2, 5, 7}));
  stride_sample_reference(4000000000u, 3, &idx);  // needs 64-bit products
  EXPECT_EQ(idx, (std::vector<uint32_t>{0, 1333333333u, 2666666666u}));
  stride_sample_reference(0, 10, &idx);
  EXPECT_TRUE(idx.empty());
}

class DepthPointsRules : public test::VkTest {};

TEST_F(DepthPointsRules, AllInvalidFrameGivesCountZeroAndWritesNothing) {
  DepthPointsConfig cfg{64, 48, 256};
  auto h = build(cfg);
  ASSERT_TRUE(h);
  std::mt19937 rng(3);
  DepthFrame f = frame_for(64, 48, 256, rng);
  const std::vector<uint16_t> zeros(64 * 48, 0), marked(64 * 48, 65535);
  const std::vector<uint16_t> far(64 * 48, 9000);
  for (const auto* d : {&zeros, &marked, &far}) {
    if (d == &far) f.range_limits = true, f.min_depth_m = 0.5, f.max_depth_m = 8.0;
    ASSERT_TRUE(h->run(f, *d).is_ok());
    const auto c = h->read_counts();
    EXPECT_EQ(c[kChunks], 64u * 48 / 16);
    EXPECT_EQ(c[kValid], 0u);
    EXPECT_EQ(c[kPoints], 0u);
  }
  std::vector<uint32_t> all(cfg.point_capacity * 4);
  const auto payload = h->points.read(*h->graph);
  std::memcpy(all.data(), payload.data(), all.size() * 4);
  for (uint32_t v : all) ASSERT_EQ(v, test::GuardedBuffer::kSentinel) << "a point was written";
  EXPECT_TRUE(h->points.guards_intact(*h->graph));
}

TEST_F(DepthPointsRules, RangeLimitsAreInclusiveAndExact) {
  const uint32_t w = 50, hgt = 40;
  DepthPointsConfig cfg{w, hgt, w * hgt};
  auto h = build(cfg);
  ASSERT_TRUE(h);
  std::mt19937 rng(11);
  auto depth = random_depth(w, hgt, rng);
  const uint16_t edges[] = {499, 500, 501, 1999, 2000, 2001};
  for (uint32_t i = 0; i < 600; ++i) depth[i * 3] = edges[i % 6];
  DepthFrame f = frame_for(w, hgt, w * hgt, rng);
  f.range_limits = true;
  f.min_depth_m = 0.5;
  f.max_depth_m = 2.0;
  expect_matches_reference(*h, f, depth, "0.5 .. 2.0 m");
  uint32_t in_range = 0;
  for (uint16_t r : depth) in_range += r >= 500 && r <= 2000;
  EXPECT_EQ(h->read_counts()[kValid], in_range);
  // TUM's depth_shift, bounds that are not multiples of a raw step, an open upper end.
  f.depth_shift = 5000;
  f.min_depth_m = 0.3;
  f.max_depth_m = 1.2345;
  expect_matches_reference(*h, f, depth, "shift 5000");
  f.max_depth_m = INFINITY;
  expect_matches_reference(*h, f, depth, "no upper bound");
  f.range_limits = false;  // off: the official rule, every non-zero raw
  expect_matches_reference(*h, f, depth, "off");
}

TEST_F(DepthPointsRules, The65535MarkerIsDroppedOnlyWhenDeclared) {
  const uint32_t w = 31, hgt = 17;
  DepthPointsConfig cfg{w, hgt, w * hgt};
  auto h = build(cfg);
  ASSERT_TRUE(h);
  std::mt19937 rng(5);
  const auto depth = random_depth(w, hgt, rng);
  const uint32_t marked = uint32_t(std::count(depth.begin(), depth.end(), uint16_t(65535)));
  ASSERT_GT(marked, 0u);
  DepthFrame f = frame_for(w, hgt, w * hgt, rng);
  f.invalid_raw = 65535;
  expect_matches_reference(*h, f, depth, "65535 invalid");
  const uint32_t dropped = h->read_counts()[kValid];
  f.invalid_raw = 0;  // a source without the marker: 65535 is 65.535 m
  expect_matches_reference(*h, f, depth, "65535 valid");
  EXPECT_EQ(h->read_counts()[kValid], dropped + marked);
  f.invalid_raw = 1000;  // any code
  expect_matches_reference(*h, f, depth, "1000 invalid");
}

TEST_F(DepthPointsRules, RejectsBadFramesAndConfigs) {
  DepthPointsConfig cfg{64, 48, 100};
  DepthPointsParamBlock b;
  std::mt19937 rng(1);
  const DepthFrame good = frame_for(64, 48, 100, rng);
  EXPECT_TRUE(encode_depth_frame(cfg, good, &b).is_ok());
  EXPECT_EQ(b.raw_lo, 1u);
  EXPECT_EQ(b.raw_hi, 65535u);
  auto bad = [&](auto edit) {
    DepthFrame f = good;
    edit(f);
    return encode_depth_frame(cfg, f, &b).code();
  };
  EXPECT_EQ(bad([](DepthFrame& f) { f.width = 65; }), StatusCode::kInvalidArgument);
  EXPECT_EQ(bad([](DepthFrame& f) { f.height = 0; }), StatusCode::kInvalidArgument);
  EXPECT_EQ(bad([](DepthFrame& f) { f.budget = 101; }), StatusCode::kCapacityExceeded);
  EXPECT_EQ(bad([](DepthFrame& f) { f.fx = 0; }), StatusCode::kInvalidArgument);
  EXPECT_EQ(bad([](DepthFrame& f) { f.cy = NAN; }), StatusCode::kInvalidArgument);
  EXPECT_EQ(bad([](DepthFrame& f) { f.depth_shift = 0; }), StatusCode::kInvalidArgument);
  EXPECT_EQ(bad([](DepthFrame& f) { f.world_from_camera[5] = INFINITY; }), StatusCode::kInvalidArgument);
  EXPECT_EQ(bad([](DepthFrame& f) { f.invalid_raw = 70000; }), StatusCode::kInvalidArgument);
  EXPECT_EQ(bad([](DepthFrame& f) { f.range_limits = true, f.min_depth_m = 2, f.max_depth_m = 1; }),
            StatusCode::kInvalidArgument);
  DepthFrame r = good;
  r.range_limits = true, r.min_depth_m = 0.5, r.max_depth_m = 2.0;
  ASSERT_TRUE(encode_depth_frame(cfg, r, &b).is_ok());
  EXPECT_EQ(b.raw_lo, 500u);
  EXPECT_EQ(b.raw_hi, 2000u);

  vk::GraphBuilder g(test::device(), test::kernels());
  auto t = g.tensor("t", 1 << 16, vk::MemoryCategory::kActivations);
  DepthPointsScratch s{t, t, t};
  EXPECT_EQ(record_depth_points(g, DepthPointsConfig{0, 48, 100}, t, t, s, t, t, kCounters).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(record_depth_points(g, cfg, t, t, s, t, t, {1, 1, 2}).code(), StatusCode::kInvalidArgument);
}

// Random data almost never tells a fused or reordered float64 sum from NOTES.md's order (the
// float32 cast hides one float64 ulp), so these frames are built to: each point's exact float64
// result is T = 1 + 2^-24, the midpoint of float32 1 and its successor (ties to even give 1),
// and any other order or a fused multiply-add lands above T.
TEST_F(DepthPointsRules, OperationOrderAndNoFusedMultiplyAddAreVisible) {
  if (!depth_points_bit_exact(test::device(), DepthPointsConfig{2, 2, 4})) GTEST_SKIP() << "no float64";
  DepthPointsConfig cfg{2, 2, 4};
  auto h = build(cfg);
  ASSERT_TRUE(h);
  const double T = 1.0 + std::ldexp(1.0, -24), s = std::ldexp(1.0, -53);
  const float one = 1.0f, above = std::nextafter(1.0f, 2.0f);
  ASSERT_EQ(float(T), one);
  ASSERT_EQ(float(T + 2 * s), above);
  // One valid pixel (u, v) = (1, 1), raw R; fx = fy = shift = 1, cx = cy = 0: x = y = z = R.
  DepthFrame f;
  f.width = f.height = 2;
  f.fx = f.fy = 1;
  f.cx = f.cy = 0;
  f.depth_shift = 1;
  f.budget = 4;
  auto run_one = [&](uint16_t raw) {
    std::vector<uint16_t> depth = {0, 0, 0, raw};
    expect_matches_reference(*h, f, depth, "crafted");
    return h->read_points(1);
  };

  // (1) Fusion: c * R is inexact with c * R - R = T + e, e > 2^-53 exactly, while the rounded
  // product gives T. Rows: c x - y, -x + c y, -x + c z (each term that could fuse is tried).
  uint16_t raw = 0;
  double c = 0;
  for (uint32_t r = 3; r < 200 && !raw; ++r) {
    const double R = r, c0 = (R + T) / R;
    for (int k = -4; k <= 4 && !raw; ++k) {
      double cand = c0;
      for (int i = 0; i < std::abs(k); ++i) cand = std::nextafter(cand, k > 0 ? 2.0 : 0.0);
      const double product = cand * R;
      if (product != R + T) continue;
      if (float(std::fma(cand, R, -R)) != float(product - R)) raw = uint16_t(r), c = cand;
    }
  }
  ASSERT_NE(raw, 0) << "no fusion-sensitive case found";
  f.world_from_camera = {c, -1, 0, 0, -1, c, 0, 0, -1, 0, c, 0, 0, 0, 0, 1};
  auto got = run_one(raw);
  for (int r = 0; r < 3; ++r) EXPECT_EQ(got[r], one) << "row " << r << ": a fused multiply-add (raw " << raw << ")";

  // (2) Order: with R = 4, products exact; rows (T, s, s, s), (s, s, T, 0), (T, s, 0, s) in
  // units of R. Left to right gives T, T + 2s, T; any other grouping gives the other side.
  const double q = 0.25;
  f.world_from_camera = {T * q, s * q, s * q, s, s * q, s * q, T * q, 0, T * q, s * q, 0, s, 0, 0, 0, 1};
  got = run_one(4);
  EXPECT_EQ(got[0], one) << "row 0 not summed left to right";
  EXPECT_EQ(got[1], above) << "row 1 not summed left to right";
  EXPECT_EQ(got[2], one) << "row 2 not summed left to right";
  EXPECT_EQ(float(T + (s + (s + s))), above);  // the alternatives really differ
  EXPECT_EQ(float(s + (s + T)), one);
  EXPECT_EQ(float(T + (s + (0 + s))), above);
}

// --- the real 7-Scenes frame, against the C++ reference and the Python reference ---

bool read_numbers(const std::string& path, size_t count, double* out) {
  std::ifstream in(path);
  if (!in) return false;
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  const char* p = text.c_str();
  for (size_t i = 0; i < count; ++i) {
    char* end = nullptr;
    out[i] = std::strtod(p, &end);
    if (end == p) return false;
    p = end;
  }
  return true;
}

std::vector<float> xyz4_from_npy(const io::NpyArray& a) {
  const size_t rows = a.header.shape[0];
  std::vector<float> out(rows * 4, 0.f);
  for (size_t r = 0; r < rows; ++r) std::memcpy(&out[r * 4], a.data.data() + r * 12, 12);
  return out;
}

TEST_F(DepthPointsRules, RealRedkitchenFrameIsBitExactWithThePythonReference) {
  if (!depth_points_bit_exact(test::device(), DepthPointsConfig{})) GTEST_SKIP() << "no float64 on this device";
  const std::string dir = source_dir() + "/../shared/data/7scenes-redkitchen";
  const std::string png = dir + "/frame-000000.depth.png", intr = dir + "/camera-intrinsics.txt",
                    pose = dir + "/frame-000000.pose.txt";
  if (source_dir().empty() || !fs::exists(png)) GTEST_SKIP() << "no depth frame at " << png;
  const cv::Mat img = cv::imread(png, cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(img.empty());
  ASSERT_EQ(img.type(), CV_16UC1);
  const uint32_t w = uint32_t(img.cols), hgt = uint32_t(img.rows);
  std::vector<uint16_t> depth(size_t(w) * hgt);
  for (uint32_t v = 0; v < hgt; ++v) std::memcpy(&depth[size_t(v) * w], img.ptr<uint16_t>(int(v)), w * 2);
  double k[9];
  std::array<double, 16> t;
  ASSERT_TRUE(read_numbers(intr, 9, k));
  ASSERT_TRUE(read_numbers(pose, 16, t.data()));

  DepthFrame f;
  f.width = w;
  f.height = hgt;
  f.fx = k[0], f.fy = k[4], f.cx = k[2], f.cy = k[5];
  f.world_from_camera = world_from_camera(kRedkitchenAlign, t);
  f.depth_shift = 1000;
  f.invalid_raw = 65535;
  f.budget = w * hgt;
  DepthPointsConfig cfg{w, hgt, w * hgt};
  auto h = build(cfg);
  ASSERT_TRUE(h);
  expect_matches_reference(*h, f, depth, "redkitchen, all points");
  const uint32_t n = h->read_counts()[kValid];
  EXPECT_GT(n, 200000u);
  const auto all = h->read_points(n);

  // Python: epref.depth_points.view_points and stride_sample on the same files.
  const std::string script = source_dir() + "/tests/ops/depth_points_expected.py";
  const fs::path out = fs::path(::testing::TempDir()) / ("ep_depth_points_" + std::to_string(::getpid()));
  fs::create_directories(out);
  const uint64_t shape[2] = {4, 4};
  ASSERT_TRUE(io::write_npy((out / "align.npy").string(), io::NpyType::kFloat64, shape, kRedkitchenAlign.data()).is_ok());
  const uint32_t budget = 10000;
  const std::string cmd = "'" + python() + "' '" + script + "' '" + png + "' '" + intr + "' '" + pose + "' '" +
                          (out / "align.npy").string() + "' 1000 65535 " + std::to_string(budget) + " '" +
                          out.string() + "'";
  const int rc = std::system(cmd.c_str());
  if (WIFEXITED(rc) && WEXITSTATUS(rc) == 77) GTEST_SKIP() << python() << " has no cv2 or numpy";
  ASSERT_TRUE(WIFEXITED(rc) && WEXITSTATUS(rc) == 0) << "failed: " << cmd;
  auto py_all = io::read_npy((out / "points.npy").string());
  auto py_sampled = io::read_npy((out / "sampled.npy").string());
  ASSERT_TRUE(py_all.has_value()) << py_all.status().message();
  ASSERT_TRUE(py_sampled.has_value()) << py_sampled.status().message();
  ASSERT_EQ(py_all->header.type, io::NpyType::kFloat32);
  ASSERT_EQ(py_all->header.shape.size(), 2u);
  ASSERT_EQ(py_all->header.shape[1], 3u);
  ASSERT_EQ(py_all->header.shape[0], n);
  EXPECT_TRUE(bits_equal(all, xyz4_from_npy(*py_all))) << "every valid pixel";

  f.budget = budget;
  ASSERT_TRUE(h->run(f, depth).is_ok());
  ASSERT_EQ(h->read_counts()[kPoints], budget);
  ASSERT_EQ(py_sampled->header.shape[0], budget);
  EXPECT_TRUE(bits_equal(h->read_points(budget), xyz4_from_npy(*py_sampled))) << "stride sample of 10000";
  fs::remove_all(out);
}

// --- the voxelizer takes the points with indirect dispatch ---

TEST_F(DepthPointsRules, FeedsTheVoxelizerThroughTheDeviceCount) {
  if (!test::device().features().int64_atomics) GTEST_SKIP() << "the voxel hash needs 64-bit atomics";
  const uint32_t w = 160, hgt = 120, budget = 5000, rows = 40000;
  constexpr uint32_t kRows = 4, kNew = 5, kBase = 6, kOverflow = 7, kWords = 8;
  DepthPointsConfig cfg{w, hgt, budget};
  vk::GraphBuilder g(test::device(), test::kernels());
  auto depth_t = g.tensor("depth", depth_points_depth_bytes(cfg), vk::MemoryCategory::kStaging);
  auto params = g.tensor("params", depth_points_param_bytes(), vk::MemoryCategory::kStaging);
  const std::vector<uint32_t> zeros(kWords, 0);
  auto counts = g.tensor("counts", kWords * 4, vk::MemoryCategory::kState, zeros.data());
  auto points = g.tensor("points", depth_points_output_bytes(cfg), vk::MemoryCategory::kActivations);
  DepthPointsScratch ds{g.tensor("chunk counts", DepthPointsScratch::chunk_bytes(cfg), vk::MemoryCategory::kActivations),
                        g.tensor("prefix", DepthPointsScratch::chunk_bytes(cfg), vk::MemoryCategory::kActivations),
                        g.tensor("blocks", DepthPointsScratch::scan_block_bytes(cfg), vk::MemoryCategory::kActivations)};
  VoxelTable table;
  table.slots = voxel_table_slots(rows, budget);
  table.keys = g.tensor("keys", VoxelTable::key_bytes(table.slots), vk::MemoryCategory::kState);
  table.vals = g.tensor("vals", VoxelTable::word_bytes(table.slots), vk::MemoryCategory::kState);
  table.rows = g.tensor("rows", VoxelTable::word_bytes(table.slots), vk::MemoryCategory::kState);
  VoxelScratch vs{g.tensor("slots", VoxelScratch::bytes_each(budget), vk::MemoryCategory::kActivations),
                  g.tensor("vflags", VoxelScratch::bytes_each(budget), vk::MemoryCategory::kActivations),
                  g.tensor("vprefix", VoxelScratch::bytes_each(budget), vk::MemoryCategory::kActivations),
                  g.tensor("vblocks", prefix_scan_scratch_bytes(budget), vk::MemoryCategory::kActivations)};
  auto coords = g.tensor("coords", uint64_t(rows) * 16, vk::MemoryCategory::kState);
  auto feats = g.tensor("feats", uint64_t(rows) * 16, vk::MemoryCategory::kState);
  record_voxel_table_clear(g, table);
  g.begin_segment("frame");
  ASSERT_TRUE(record_depth_points(g, cfg, depth_t, params, ds, points, counts, kCounters).is_ok());
  VoxelizeParams vp;
  vp.point_capacity = budget;
  vp.row_capacity = rows;
  ASSERT_TRUE(record_voxelize(g, vp, points, table, vs, coords, feats, counts, {kPoints, kRows, kNew, kBase, kOverflow})
                  .is_ok());
  auto built = g.build();
  ASSERT_TRUE(built.has_value()) << built.status().message();
  auto& graph = *built;
  ASSERT_TRUE(graph->run(0).is_ok());

  std::mt19937 rng(23);
  VoxelSetReference ref;
  for (int frame = 0; frame < 3; ++frame) {
    DepthFrame f = frame_for(w, hgt, frame == 1 ? 1000 : budget, rng);
    const auto depth = frame == 2 ? std::vector<uint16_t>(w * hgt, 0) : random_depth(w, hgt, rng);
    DepthPointsParamBlock b;
    ASSERT_TRUE(encode_depth_frame(cfg, f, &b).is_ok());
    ASSERT_TRUE(graph->write(depth_t, depth.data(), depth.size() * 2).is_ok());
    ASSERT_TRUE(graph->write(params, &b, sizeof(b)).is_ok());
    ASSERT_TRUE(graph->run(1).is_ok());
    std::vector<float> pts;
    depth_points_reference(f, depth.data(), &pts);
    voxelize_reference(vp, pts.data(), uint32_t(pts.size() / 4), &ref);
    std::vector<uint32_t> c(kWords);
    ASSERT_TRUE(graph->download(counts, c.data(), kWords * 4).is_ok());
    ASSERT_EQ(c[kPoints], pts.size() / 4);
    ASSERT_EQ(c[kRows], ref.coords.size()) << "frame " << frame;
    std::vector<int32_t> got(ref.coords.size() * 4);
    ASSERT_TRUE(graph->download(coords, got.data(), got.size() * 4).is_ok());
    for (size_t r = 0; r < ref.coords.size(); ++r)
      for (int a = 0; a < 3; ++a) ASSERT_EQ(got[r * 4 + a], ref.coords[r][a]) << "row " << r << " frame " << frame;
  }
}

// --- no allocation in the frame loop ---

TEST(DepthPointsZeroAllocation, ManyFramesAfterStartUpAllocateNothing) {
  if (!alloc::hooks_installed()) GTEST_SKIP() << "allocation hooks not linked";
  alloc::register_project_thread();
  auto ctx = vk::Context::create(vk::options_from_environment());
  ASSERT_TRUE(ctx.has_value()) << ctx.status().message();
  auto kernels = vk::KernelCache::create(**ctx);
  ASSERT_TRUE(kernels.has_value());
  const DepthPointsConfig cfg{160, 120, 4000};
  vk::GraphBuilder g(**ctx, **kernels);
  auto depth_t = g.tensor("depth", depth_points_depth_bytes(cfg), vk::MemoryCategory::kStaging);
  auto params = g.tensor("params", depth_points_param_bytes(), vk::MemoryCategory::kStaging);
  auto counts = g.tensor("counts", kCountWords * 4, vk::MemoryCategory::kActivations);
  auto points = g.tensor("points", depth_points_output_bytes(cfg), vk::MemoryCategory::kActivations);
  auto readback = g.tensor("readback", kCountWords * 4 + depth_points_output_bytes(cfg), vk::MemoryCategory::kStaging);
  DepthPointsScratch s{g.tensor("chunk counts", DepthPointsScratch::chunk_bytes(cfg), vk::MemoryCategory::kActivations),
                       g.tensor("prefix", DepthPointsScratch::chunk_bytes(cfg), vk::MemoryCategory::kActivations),
                       g.tensor("blocks", DepthPointsScratch::scan_block_bytes(cfg), vk::MemoryCategory::kActivations)};
  ASSERT_TRUE(record_depth_points(g, cfg, depth_t, params, s, points, counts, kCounters).is_ok());
  g.copy(counts, 0, readback, 0, kCountWords * 4);
  g.copy(points, 0, readback, kCountWords * 4, depth_points_output_bytes(cfg));
  auto graph = g.build();
  ASSERT_TRUE(graph.has_value()) << graph.status().message();

  // Start-up: a few frames and their expected counts, prepared before sealing.
  std::mt19937 rng(31);
  constexpr int kFrames = 4;
  std::vector<std::vector<uint16_t>> depths;
  std::vector<DepthFrame> frames;
  std::vector<uint32_t> want_points;
  for (int i = 0; i < kFrames; ++i) {
    frames.push_back(frame_for(i == 3 ? 97 : 160, i == 3 ? 61 : 120, i == 1 ? 4000 : 1500, rng));
    depths.push_back(i == 2 ? std::vector<uint16_t>(160 * 120, 0) : random_depth(160, 120, rng));
    std::vector<float> pts;
    depth_points_reference(frames.back(), depths.back().data(), &pts);
    want_points.push_back(uint32_t(pts.size() / 4));
  }
  (*ctx)->seal();
  const alloc::Counts before = alloc::snapshot();
  const vk::CreationCounts created_before = (*ctx)->creation_counts();

  constexpr int kRounds = 200;
  int failures = 0, wrong = 0;
  for (int round = 0; round < kRounds; ++round) {
    const int i = round % kFrames;
    DepthPointsParamBlock block;
    failures += !encode_depth_frame(cfg, frames[i], &block).is_ok();
    failures += !(*graph)->write(depth_t, depths[i].data(), (depths[i].size() + 1) / 2 * 4).is_ok();
    failures += !(*graph)->write(params, &block, sizeof(block)).is_ok();
    failures += !(*graph)->run(0).is_ok();
    uint32_t c[kCountWords];
    failures += !(*graph)->read(readback, c, sizeof(c)).is_ok();
    wrong += c[kPoints] != want_points[i];
  }
  const alloc::Counts used = alloc::difference(alloc::snapshot(), before);
  const vk::CreationCounts created_after = (*ctx)->creation_counts();
  (*ctx)->unseal_for_teardown();
  EXPECT_EQ(failures, 0);
  EXPECT_EQ(wrong, 0);
  EXPECT_EQ(used.project_new, 0u) << "operator new on a project thread after start-up";
  EXPECT_EQ(used.project_malloc, 0u) << "malloc on a project thread after start-up";
  EXPECT_EQ(created_after.objects, created_before.objects);
  EXPECT_EQ(created_after.allocations, created_before.allocations);
  EXPECT_EQ(created_after.refused, created_before.refused);
  std::printf("driver allocations per frame: %.2f (reported, not asserted)\n", double(used.driver) / kRounds);
}

}  // namespace
}  // namespace ep::ops
