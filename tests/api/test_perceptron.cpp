// embodied::Perceptron through its public header only:
//   - pushing 24 frames makes no heap allocation on the calling thread and no Vulkan creation
//     (from the first frame on: open() made everything); the first push drops the shader
//     compiler's code pages;
//   - the capacities left at 0 come from the model file;
//   - a bad frame (no image, a pose that is not rigid, an image larger than planned, time going
//     back) is refused as a value and changes nothing: the next answer equals that of a
//     perceptron that never saw it, which was given the same frames as RGB instead of BGR;
//   - a missing file, a model of another kind and impossible capacities are refused at open().
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "embodied/api/perceptron.h"
#include "embodied/core/alloc_stats.h"
#include "embodied/drivers/synthetic/synthetic_source.h"
#include "embodied/model/model_file.h"

namespace {

constexpr uint32_t kWidth = 160, kHeight = 120;

std::string tiny(const char* name) { return std::string(EP_TINY_MODEL_DIR) + "/" + name; }

embodied::Options small_options() {
  embodied::Options o;
  if (const char* d = std::getenv("EP_VK_DEVICE")) o.device = d;
  o.capacities.views = 8;
  o.capacities.points_per_frame = 1500;
  o.capacities.voxels = 60000;
  o.capacities.max_boxes = 500;
  o.capacities.image_width = kWidth;
  o.capacities.image_height = kHeight;
  o.map_radius = 2.5f;
  return o;
}

// Frames of the synthetic room, rendered before any is pushed, in both channel orders.
struct RoomFrame {
  std::vector<uint8_t> bgr, rgb;
  std::vector<uint16_t> depth;
  embodied::Frame frame;  // over bgr
  embodied::Frame as_rgb() const {
    embodied::Frame f = frame;
    f.colour = rgb.data();
    f.format = embodied::PixelFormat::kRgb8;
    return f;
  }
};

embodied::Intrinsics intrinsics(const Eigen::Matrix4d& k) { return {k(0, 0), k(1, 1), k(0, 2), k(1, 2)}; }

std::vector<RoomFrame> render_room(uint32_t n) {
  ep::drivers::SyntheticOptions so;
  so.frames = n;
  so.width = kWidth;
  so.height = kHeight;
  ep::drivers::SyntheticSource source("synthetic:", so);
  std::vector<RoomFrame> out;
  if (!source.open(ep::drivers::FrameCapacities{kWidth, kHeight, kWidth, kHeight, 0}).is_ok()) return out;
  auto frame = ep::drivers::Frame::allocate(source.info().capacities());
  if (!frame) return out;
  out.resize(n);
  for (uint32_t i = 0; i < n; ++i) {
    if (!source.next(*frame, std::chrono::milliseconds(1000)).is_ok()) return {};
    const ep::drivers::Frame& f = *frame;
    RoomFrame& r = out[i];
    const size_t pixels = size_t(f.colour_width) * f.colour_height;
    r.bgr.assign(f.colour(), f.colour() + pixels * 3);
    r.rgb = r.bgr;
    for (size_t p = 0; p < pixels; ++p) std::swap(r.rgb[3 * p], r.rgb[3 * p + 2]);
    r.depth.assign(f.depth(), f.depth() + size_t(f.depth_width) * f.depth_height);
    embodied::Frame& e = r.frame;
    e.colour = r.bgr.data();
    e.format = embodied::PixelFormat::kBgr8;
    e.width = f.colour_width;
    e.height = f.colour_height;
    e.colour_intrinsics = intrinsics(f.cam2img);
    e.depth = r.depth.data();
    e.depth_width = f.depth_width;
    e.depth_height = f.depth_height;
    e.depth_intrinsics = intrinsics(f.depth_cam2img);
    e.depth_units_per_metre = f.depth_shift;
    const Eigen::Matrix4d pose = f.axis_align * f.cam2global;  // the axis-aligned world: z up
    for (int a = 0; a < 4; ++a)
      for (int b = 0; b < 4; ++b) e.camera_to_world[a * 4 + b] = pose(a, b);
    e.timestamp = f.timestamp;
  }
  return out;
}

class Perceptron : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::filesystem::exists(tiny("detection.epm"))) GTEST_SKIP() << "no tiny detection model (fixture ep_tiny_models)";
  }
  static std::unique_ptr<embodied::Perceptron> open(const embodied::Options& o = small_options()) {
    auto p = embodied::Perceptron::open(tiny("detection.epm"), o);
    EXPECT_TRUE(p.has_value()) << p.status().message();
    return p ? std::move(p).value() : nullptr;
  }
};

TEST_F(Perceptron, PushesAllocateNothing) {
  ASSERT_TRUE(ep::alloc::hooks_installed()) << "this binary must link the allocation interposers";
  ep::alloc::register_project_thread();
  constexpr uint32_t kFrames = 24;  // the 8-view window wraps three times
  const std::vector<RoomFrame> frames = render_room(kFrames);
  ASSERT_EQ(frames.size(), kFrames);
  auto p = open();
  ASSERT_TRUE(p);
  const embodied::Footprint before = p->footprint();
  EXPECT_GT(before.device_bytes, 0u);
  EXPECT_GT(before.vulkan_allocations, 0u);
  const ep::alloc::Counts heap_before = ep::alloc::snapshot();
  uint32_t failures = 0, answered = 0, with_boxes = 0;
  for (uint32_t i = 0; i < kFrames; ++i) {
    if (!p->push(frames[i].frame).is_ok()) {
      ++failures;
      continue;
    }
    const embodied::Answer& a = p->answer();
    answered += a.frame == int64_t(i);
    with_boxes += a.box_count > 0;
  }
  const ep::alloc::Counts heap = ep::alloc::difference(ep::alloc::snapshot(), heap_before);
  const embodied::Footprint after = p->footprint();
  EXPECT_EQ(failures, 0u);
  EXPECT_EQ(answered, kFrames);
  EXPECT_EQ(heap.project_new, 0u) << "operator new in push()";
  EXPECT_EQ(heap.project_malloc, 0u) << "malloc in push()";
  EXPECT_EQ(after.vulkan_objects, before.vulkan_objects);
  EXPECT_EQ(after.vulkan_allocations, before.vulkan_allocations);
  EXPECT_EQ(after.refused_creations, 0u);
  EXPECT_EQ(after.device_bytes, before.device_bytes);
  // The first push dropped the shader compiler's code pages (lavapipe compiles with libLLVM),
  // and the 23 pushes after it answered as before.
  EXPECT_EQ(before.compiler_code_released_bytes, 0u);
  if (std::string(p->device_name()).find("llvmpipe") != std::string::npos) {
    EXPECT_GT(after.compiler_code_released_bytes, 0u);
  }
  const embodied::Answer& a = p->answer();
  EXPECT_EQ(a.counters.frames, kFrames);
  EXPECT_EQ(a.counters.refused_frames, 0u);
  EXPECT_GT(a.voxels, 1000u);
  EXPECT_LE(a.voxels, p->capacities().voxels);
  EXPECT_LE(a.box_count, p->capacities().max_boxes);
  EXPECT_GT(with_boxes, 0u) << "the random tiny model gives boxes on most frames";
  for (size_t i = 0; i < a.box_count; ++i) {
    EXPECT_LT(a.boxes[i].label, p->class_count());
    EXPECT_STRNE(p->class_name(a.boxes[i].label), "");
    for (float v : a.boxes[i].box) EXPECT_TRUE(std::isfinite(v));
  }
  std::printf("%u pushes: driver allocations per frame %.1f (reported, not asserted)\n", kFrames,
              double(heap.driver + heap.codec) / kFrames);
}

TEST_F(Perceptron, CapacitiesLeftAtZeroComeFromTheModel) {
  auto m = ep::model::ModelFile::open(tiny("detection.epm"));
  ASSERT_TRUE(m.has_value()) << m.status().message();
  embodied::Options o = small_options();
  o.capacities.views = 0;
  o.capacities.points_per_frame = 0;
  o.capacities.max_boxes = 0;
  auto p = open(o);
  ASSERT_TRUE(p);
  EXPECT_EQ(int64_t(p->capacities().views), *m->get_int("mode.continuous.n_views"));
  EXPECT_EQ(int64_t(p->capacities().points_per_frame), *m->get_int("points.per_view"));
  EXPECT_EQ(p->capacities().voxels, 60000u);
  EXPECT_EQ(p->capacities().max_boxes, 1000u);
  EXPECT_EQ(p->capacities().depth_width, kWidth);  // the colour size
  EXPECT_EQ(p->capacities().depth_height, kHeight);
  EXPECT_EQ(p->class_count(), m->class_names().size());
  EXPECT_STREQ(p->class_name(uint32_t(p->class_count())), "");
  EXPECT_EQ(p->answer().frame, -1);
  EXPECT_EQ(p->answer().box_count, 0u);
}

void expect_same_answer(const embodied::Answer& a, const embodied::Answer& b) {
  EXPECT_EQ(a.frame, b.frame);
  EXPECT_EQ(a.points, b.points);
  EXPECT_EQ(a.voxels, b.voxels);
  ASSERT_EQ(a.box_count, b.box_count);
  for (size_t i = 0; i < a.box_count; ++i) {
    EXPECT_EQ(a.boxes[i].label, b.boxes[i].label) << "box " << i;
    EXPECT_EQ(a.boxes[i].score, b.boxes[i].score) << "box " << i;
    EXPECT_EQ(0, std::memcmp(a.boxes[i].box.data(), b.boxes[i].box.data(), sizeof(float) * 9)) << "box " << i;
  }
}

TEST_F(Perceptron, BadFramesAreRefusedAndChangeNothingAndRgbEqualsBgr) {
  const std::vector<RoomFrame> frames = render_room(3);
  ASSERT_EQ(frames.size(), 3u);
  auto p = open();
  auto reference = open();
  ASSERT_TRUE(p && reference);
  ASSERT_TRUE(p->push(frames[0].frame).is_ok());
  ASSERT_TRUE(reference->push(frames[0].as_rgb()).is_ok());
  expect_same_answer(p->answer(), reference->answer());

  std::vector<uint8_t> big(size_t(kWidth + 16) * kHeight * 3, 100);
  struct Bad {
    const char* what;
    embodied::Frame frame;
  };
  std::vector<Bad> bad;
  bad.push_back({"no colour image", frames[1].frame});
  bad.back().frame.colour = nullptr;
  bad.push_back({"NaN in the pose", frames[1].frame});
  bad.back().frame.camera_to_world[3] = std::numeric_limits<double>::quiet_NaN();
  bad.push_back({"scaled rotation", frames[1].frame});
  for (int i = 0; i < 3; ++i) bad.back().frame.camera_to_world[i * 5] *= 1.2;
  bad.push_back({"RGB image larger than planned", frames[1].as_rgb()});
  bad.back().frame.colour = big.data();
  bad.back().frame.width = kWidth + 16;
  bad.push_back({"no depth", frames[1].frame});
  bad.back().frame.depth = nullptr;
  bad.push_back({"time going back", frames[1].frame});
  bad.back().frame.timestamp = frames[0].frame.timestamp - 1;
  uint64_t refused = 0;
  for (const Bad& b : bad) {
    const embodied::Status s = p->push(b.frame);
    EXPECT_EQ(s.code(), embodied::StatusCode::kInvalidArgument) << b.what << ": " << s.message();
    EXPECT_GT(std::strlen(s.message()), 0u) << b.what;
    EXPECT_EQ(p->answer().counters.refused_frames, ++refused) << b.what;
    EXPECT_EQ(p->answer().frame, 0) << b.what;
  }
  for (int i = 1; i < 3; ++i) {
    ASSERT_TRUE(p->push(frames[i].frame).is_ok());
    ASSERT_TRUE(reference->push(frames[i].as_rgb()).is_ok());
    expect_same_answer(p->answer(), reference->answer());
  }
  EXPECT_EQ(p->answer().counters.frames, 3u);
  EXPECT_EQ(reference->answer().counters.refused_frames, 0u);
}

TEST_F(Perceptron, OpenRefusesWhatCannotWork) {
  auto missing = embodied::Perceptron::open(tiny("no-such-model.epm"), small_options());
  ASSERT_FALSE(missing.has_value());
  EXPECT_NE(std::string(missing.status().message()).find("no-such-model.epm"), std::string::npos)
      << missing.status().message();
  if (std::filesystem::exists(tiny("occupancy.epm"))) {
    auto other = embodied::Perceptron::open(tiny("occupancy.epm"), small_options());
    ASSERT_FALSE(other.has_value());
    EXPECT_EQ(other.status().code(), embodied::StatusCode::kInvalidArgument);
    EXPECT_NE(std::string(other.status().message()).find("not a detection model"), std::string::npos);
  }
  embodied::Options o = small_options();
  o.capacities.image_width = 0;
  auto zero = embodied::Perceptron::open(tiny("detection.epm"), o);
  ASSERT_FALSE(zero.has_value());
  EXPECT_EQ(zero.status().code(), embodied::StatusCode::kInvalidArgument);
}

}  // namespace
