// The continuous detector over many frames at tiny widths (the tiny random model of the model
// tests' fixture, the generated synthetic: room at 160x120, 2000 points per frame):
//   - after the first frame, pushing 200+ frames makes no heap allocation on project threads
//     and creates no Vulkan object or memory (the window wraps, the rolling map evicts by radius
//     and for room, so nothing overflows);
//   - a frame with a non-finite pose, a non-rigid pose, an image larger than planned or a
//     timestamp going back is refused with a status and changes nothing: the next valid frame's
//     answer equals that of a run that never saw the bad frames;
//   - a frame without valid depth is accepted (its image is fused, it adds no points) and counted;
//   - multi-view: the scene's given points (set_scene_points) are the network's input in place of
//     the depth, for one answer; too many, a non-finite one or continuous mode are refused and
//     change nothing.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <span>
#include <vector>

#include "embodied/core/alloc_stats.h"
#include "embodied/core/process_memory.h"
#include "embodied/model/model_file.h"
#include "embodied/perception/detector.h"
#include "support/vk_fixture.h"
#include "embodied/drivers/synthetic/synthetic_source.h"
#include "embodied/session/frame_input.h"

namespace ep {
namespace {

using perception::Detector;
using perception::FrameInput;

constexpr uint32_t kWidth = 160, kHeight = 120;

uint64_t rss_now() {
  auto m = read_process_memory();
  return m ? m->rss_bytes : 0;
}

std::string model_path() { return std::string(EP_TINY_MODEL_DIR) + "/detection.epm"; }

// Renders frames of the synthetic room (a loop of `total` frames) on demand.
class Frames {
 public:
  explicit Frames(uint64_t total) : source_("synthetic:", options(total)) {}
  Status open() {
    EP_RETURN_IF_ERROR(source_.open(drivers::FrameCapacities{kWidth, kHeight, kWidth, kHeight, 0}));
    EP_ASSIGN_OR_RETURN(frame_, drivers::Frame::allocate(source_.info().capacities()));
    return Status::ok();
  }
  // The next frame, as the detector sees it (valid until the next call).
  Expected<FrameInput> next() {
    EP_RETURN_IF_ERROR(source_.next(frame_, std::chrono::milliseconds(1000)));
    return session::to_frame_input(frame_);
  }

 private:
  static drivers::SyntheticOptions options(uint64_t total) {
    drivers::SyntheticOptions o;
    o.frames = total;
    o.width = kWidth;
    o.height = kHeight;
    return o;
  }
  drivers::SyntheticSource source_;
  drivers::Frame frame_;
};

class DetectorFrames : public test::VkTest {
 protected:
  void SetUp() override {
    test::VkTest::SetUp();
    if (!std::filesystem::exists(model_path())) GTEST_SKIP() << "no tiny detection model (fixture ep_tiny_models)";
    auto m = model::ModelFile::open(model_path());
    ASSERT_TRUE(m.has_value()) << m.status().message();
    model_ = std::make_unique<model::ModelFile>(std::move(m).value());
  }

  static perception::DetectorCapacities capacities(uint32_t window) {
    perception::DetectorCapacities cap;
    cap.window_views = window;
    cap.image_width = cap.depth_width = kWidth;
    cap.image_height = cap.depth_height = kHeight;
    cap.points_per_frame = 1500;
    cap.voxels = 60000;
    cap.surface_m2 = 60.f;
    cap.head_rows = 60000;
    cap.max_boxes = 4000;
    return cap;
  }

  std::unique_ptr<Detector> make(uint32_t window, float map_radius = 0.f) {
    perception::DetectorOptions opt;
    opt.prune_budget = 2000;  // the head's generated levels stay small at tiny widths (CI time)
    opt.map_radius = map_radius;
    auto d = Detector::create(test::device(), test::kernels(), *model_, perception::DetectionMode::kContinuous,
                              capacities(window), opt);
    EXPECT_TRUE(d.has_value()) << d.status().message();
    return d ? std::move(d).value() : nullptr;
  }

  std::unique_ptr<model::ModelFile> model_;
};

// Bitwise comparison of two answers (boxes, labels, scores, point and voxel counts).
void expect_same_answer(const perception::DetectionResult& a, const perception::DetectionResult& b, const char* where) {
  EXPECT_EQ(a.frame, b.frame) << where;
  EXPECT_EQ(a.points, b.points) << where;
  EXPECT_EQ(a.voxels, b.voxels) << where;
  ASSERT_EQ(a.boxes.size(), b.boxes.size()) << where;
  for (size_t i = 0; i < a.boxes.size(); ++i) {
    EXPECT_EQ(a.boxes[i].label, b.boxes[i].label) << where << " box " << i;
    EXPECT_EQ(a.boxes[i].score, b.boxes[i].score) << where << " box " << i;
    for (int k = 0; k < 9; ++k) EXPECT_EQ(a.boxes[i].box[k], b.boxes[i].box[k]) << where << " box " << i << " value " << k;
  }
}

TEST_F(DetectorFrames, TwoHundredFramesAfterTheFirstAllocateNothing) {
  ASSERT_TRUE(alloc::hooks_installed()) << "this binary must link the allocation interposers";
  alloc::register_project_thread();
  constexpr uint32_t kFrames = 210;
  Frames frames(kFrames + 1);
  ASSERT_TRUE(frames.open().is_ok());
  auto det = make(/*window=*/8, /*map_radius=*/2.5f);  // the window wraps and evicts many times
  ASSERT_TRUE(det);
  auto first = frames.next();
  ASSERT_TRUE(first.has_value()) << first.status().message();
  ASSERT_TRUE(det->push_frame(*first).is_ok());

  test::device().seal();
  const alloc::Counts heap_before = alloc::snapshot();
  const vk::CreationCounts vk_before = test::device().creation_counts();
  const uint64_t rss_before = rss_now();
  uint32_t failures = 0, answered = 0, boxes = 0, voxels = 0;
  for (uint32_t i = 0; i < kFrames; ++i) {
    auto f = frames.next();
    if (!f) {
      ++failures;
      continue;
    }
    if (!det->push_frame(*f).is_ok()) {
      ++failures;
      continue;
    }
    answered += det->answer().frame == f->index;
    boxes += det->answer().boxes.empty() ? 0 : 1;
    voxels = det->answer().voxels;
  }
  const alloc::Counts heap = alloc::difference(alloc::snapshot(), heap_before);
  const vk::CreationCounts vk_after = test::device().creation_counts();
  const uint64_t rss_after = rss_now();
  test::device().unseal_for_teardown();

  EXPECT_EQ(failures, 0u);
  EXPECT_EQ(answered, kFrames);
  EXPECT_EQ(heap.project_new, 0u) << "operator new on a project thread after the first frame";
  EXPECT_EQ(heap.project_malloc, 0u) << "malloc on a project thread after the first frame";
  EXPECT_EQ(vk_after.objects, vk_before.objects);
  EXPECT_EQ(vk_after.allocations, vk_before.allocations);
  EXPECT_EQ(vk_after.refused, vk_before.refused);
  EXPECT_EQ(det->counters().refused_frames, 0u);
  // The room outgrows the voxel capacity within these frames: the rolling map evicts (the
  // voxels beyond 2.5 m of the camera, the oldest when the set could not take another frame).
  EXPECT_GT(voxels, 1000u);
  EXPECT_LE(voxels, capacities(8).voxels);
  EXPECT_GT(det->counters().voxels_evicted, 0u);
  EXPECT_EQ(det->counters().voxel_overflow, 0u);
  EXPECT_GT(boxes, 0u) << "the random tiny model gives boxes on most frames";
  std::printf("%u frames: driver allocations per frame %.1f (reported, not asserted); RSS %.1f -> %.1f MiB; %u voxels\n",
              kFrames, double(heap.driver + heap.codec) / kFrames, rss_before / 1048576.0, rss_after / 1048576.0, voxels);
}

// The bad frames of issue 5, each refused with kInvalidArgument and a message.
struct BadFrame {
  const char* what;
  void (*spoil)(FrameInput& f, std::vector<uint8_t>& big_image, std::vector<uint16_t>& big_depth);
};

const BadFrame kBadFrames[] = {
    {"NaN in the pose", [](FrameInput& f, auto&, auto&) { f.cam2global[3] = std::numeric_limits<double>::quiet_NaN(); }},
    {"infinite pose", [](FrameInput& f, auto&, auto&) { f.cam2global[0] = std::numeric_limits<double>::infinity(); }},
    {"scaled rotation (not rigid)",
     [](FrameInput& f, auto&, auto&) {
       for (int i = 0; i < 3; ++i)
         for (int j = 0; j < 3; ++j) f.cam2global[i * 4 + j] *= 1.1;
     }},
    {"sheared rotation (not rigid)", [](FrameInput& f, auto&, auto&) { f.cam2global[1] += 0.2; }},
    {"reflection (det -1)",
     [](FrameInput& f, auto&, auto&) {
       for (int j = 0; j < 3; ++j) f.cam2global[j] = -f.cam2global[j];
     }},
    {"bad last row", [](FrameInput& f, auto&, auto&) { f.cam2global[12] = 0.5; }},
    {"pose refused upstream (pose source)", [](FrameInput& f, auto&, auto&) { f.pose_valid = false; }},
    {"colour image larger than planned",
     [](FrameInput& f, std::vector<uint8_t>& img, auto&) {
       img.assign(size_t(kWidth + 32) * kHeight * 3, 128);
       f.bgr = img.data();
       f.width = kWidth + 32;
       f.stride = size_t(f.width) * 3;
     }},
    {"depth image larger than planned",
     [](FrameInput& f, auto&, std::vector<uint16_t>& depth) {
       depth.assign(size_t(kWidth) * (kHeight + 8), 1500);
       f.depth = depth.data();
       f.depth_height = kHeight + 8;
     }},
    {"timestamp going back", [](FrameInput& f, auto&, auto&) { f.timestamp -= 1.0; }},
    {"NaN in the intrinsics", [](FrameInput& f, auto&, auto&) { f.cam2img[0] = std::numeric_limits<double>::quiet_NaN(); }},
    {"NaN in the depth intrinsics",
     [](FrameInput& f, auto&, auto&) { f.depth_cam2img[5] = std::numeric_limits<double>::quiet_NaN(); }},
    {"singular axis alignment", [](FrameInput& f, auto&, auto&) { f.axis_align = {}; }},
    {"no colour image", [](FrameInput& f, auto&, auto&) { f.bgr = nullptr; }},
};

TEST_F(DetectorFrames, BadFramesAreRefusedAndChangeNothing) {
  constexpr uint32_t kFrames = 6, kWindow = 3;  // the window wraps: evictions happen after bad frames too
  auto clean = make(kWindow);
  auto mixed = make(kWindow);
  ASSERT_TRUE(clean && mixed);
  Frames a(kFrames), b(kFrames);
  ASSERT_TRUE(a.open().is_ok() && b.open().is_ok());
  uint64_t refused = 0;
  size_t bad = 0;
  std::vector<uint8_t> big_image;
  std::vector<uint16_t> big_depth;
  for (uint32_t i = 0; i < kFrames; ++i) {
    auto fa = a.next();
    auto fb = b.next();
    ASSERT_TRUE(fa && fb);
    ASSERT_TRUE(clean->push_frame(*fa).is_ok());
    // Before every valid frame after the first, a few bad ones (all of them over the run).
    for (int k = 0; i > 0 && k < 3 && bad < std::size(kBadFrames); ++k, ++bad) {
      FrameInput spoilt = *fb;
      kBadFrames[bad].spoil(spoilt, big_image, big_depth);
      const Status s = mixed->push_frame(spoilt);
      EXPECT_FALSE(s.is_ok()) << kBadFrames[bad].what << " was accepted";
      EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << kBadFrames[bad].what << ": " << s.message();
      EXPECT_NE(std::string(s.message()), "") << kBadFrames[bad].what;
      ++refused;
      EXPECT_EQ(mixed->counters().refused_frames, refused) << kBadFrames[bad].what;
    }
    ASSERT_TRUE(mixed->push_frame(*fb).is_ok()) << "frame " << i;
    expect_same_answer(clean->answer(), mixed->answer(), "after the bad frames");
  }
  EXPECT_EQ(bad, std::size(kBadFrames)) << "every bad frame was tried";
  EXPECT_EQ(mixed->counters().frames, clean->counters().frames);
  EXPECT_EQ(clean->counters().refused_frames, 0u);
}

// The window fusion's dispatches do not grow with the window: the whole recorded pipeline has
// as many dispatches for a 4-view window as for a 16-view one (the window's maps are one tensor
// per level, the update loops over the slots on the device).
TEST_F(DetectorFrames, DispatchCountDoesNotDependOnTheWindowLength) {
  auto four = make(4);
  auto sixteen = make(16);
  ASSERT_TRUE(four && sixteen);
  EXPECT_GT(four->device_footprint().dispatches, 0u);
  EXPECT_EQ(four->device_footprint().dispatches, sixteen->device_footprint().dispatches);
}

TEST_F(DetectorFrames, FrameWithoutValidDepthIsAcceptedAndCounted) {
  auto det = make(4);
  ASSERT_TRUE(det);
  Frames frames(4);
  ASSERT_TRUE(frames.open().is_ok());
  auto f0 = frames.next();
  ASSERT_TRUE(f0);
  ASSERT_TRUE(det->push_frame(*f0).is_ok());
  const uint32_t voxels = det->answer().voxels;
  EXPECT_GT(voxels, 0u);

  auto f1 = frames.next();
  ASSERT_TRUE(f1);
  std::vector<uint16_t> zeros(size_t(f1->depth_width) * f1->depth_height, 0);
  FrameInput empty = *f1;
  empty.depth = zeros.data();
  const Status s = det->push_frame(empty);
  ASSERT_TRUE(s.is_ok()) << s.message();
  EXPECT_EQ(det->counters().frames_without_depth, 1u);
  EXPECT_EQ(det->counters().refused_frames, 0u);
  EXPECT_EQ(det->answer().frame, f1->index);
  EXPECT_EQ(det->answer().points, 0u);
  EXPECT_EQ(det->answer().voxels, voxels) << "a frame without depth adds no voxels";

  // The same depth marked invalid by the source's code (7-Scenes: 65535) is no depth either.
  auto f2 = frames.next();
  ASSERT_TRUE(f2);
  std::vector<uint16_t> invalid(size_t(f2->depth_width) * f2->depth_height, 65535);
  FrameInput marked = *f2;
  marked.depth = invalid.data();
  marked.invalid_depth = 65535;
  ASSERT_TRUE(det->push_frame(marked).is_ok());
  EXPECT_EQ(det->counters().frames_without_depth, 2u);
  EXPECT_EQ(det->answer().voxels, voxels);

  auto f3 = frames.next();
  ASSERT_TRUE(f3);
  ASSERT_TRUE(det->push_frame(*f3).is_ok());
  EXPECT_GT(det->answer().points, 0u);
  EXPECT_GE(det->answer().voxels, voxels);
  EXPECT_EQ(det->counters().frames, 4u);
}

// One point per 1 cm voxel, strictly inside it: the voxel set's representatives are these rows.
std::vector<float> lattice(uint32_t n) {
  std::vector<float> p;
  for (uint32_t i = 0; i < n; ++i) {
    p.push_back(-0.5f + 0.03f * float(i % 10) + 0.004f);
    p.push_back(-0.5f + 0.03f * float((i / 10) % 10) + 0.004f);
    p.push_back(0.2f + 0.03f * float(i / 100) + 0.004f);
  }
  return p;
}

std::vector<std::array<float, 3>> sorted_rows(std::span<const float> xyz) {
  std::vector<std::array<float, 3>> r(xyz.size() / 3);
  for (size_t i = 0; i < r.size(); ++i) r[i] = {xyz[i * 3], xyz[i * 3 + 1], xyz[i * 3 + 2]};
  std::sort(r.begin(), r.end());
  return r;
}

TEST_F(DetectorFrames, MultiviewSceneGivenPointsAreTheInputAndRefusalsChangeNothing) {
  perception::DetectorCapacities cap = capacities(2);
  cap.scene_points = 5000;
  perception::DetectorOptions opt;
  opt.prune_budget = 2000;
  auto made = Detector::create(test::device(), test::kernels(), *model_, perception::DetectionMode::kMultiview, cap, opt);
  ASSERT_TRUE(made.has_value()) << made.status().message();
  Detector& det = **made;
  auto continuous = make(2);
  ASSERT_TRUE(continuous);
  const std::vector<float> given = lattice(1000);
  EXPECT_EQ(continuous->set_scene_points(given).code(), StatusCode::kFailedPrecondition);

  std::vector<float> too_many(size_t(cap.scene_points + 1) * 3, 0.f);
  EXPECT_EQ(det.set_scene_points(too_many).code(), StatusCode::kCapacityExceeded);
  ASSERT_TRUE(det.set_scene_points(given).is_ok());
  std::vector<float> bad = given;
  bad[7] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(det.set_scene_points(bad).code(), StatusCode::kInvalidArgument);  // the given set stays

  Frames frames(4);
  ASSERT_TRUE(frames.open().is_ok());
  std::vector<float> seen(size_t(cap.scene_points) * 3);
  for (int answer = 0; answer < 2; ++answer) {
    for (int v = 0; v < 2; ++v) {
      auto f = frames.next();
      ASSERT_TRUE(f);
      ASSERT_TRUE(det.push_frame(*f).is_ok());
    }
    ASSERT_TRUE(det.finish().is_ok());
    auto n = det.copy_voxel_points(seen);
    ASSERT_TRUE(n.has_value()) << n.status().message();
    const std::span<const float> voxels(seen.data(), size_t(*n) * 3);
    if (answer == 0) {  // the given points, and nothing of the views' depth
      EXPECT_EQ(det.answer().points, 1000u);
      EXPECT_EQ(det.answer().voxels, 1000u);
      EXPECT_EQ(sorted_rows(voxels), sorted_rows(given));
    } else {  // the next answer is the views' own again
      EXPECT_GT(det.answer().points, 0u);
      EXPECT_NE(sorted_rows(voxels), sorted_rows(given));
    }
  }
}

}  // namespace
}  // namespace ep
