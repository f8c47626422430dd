// The incremental pipeline against the same pipeline recomputing every row (the options'
// full_recompute), frame by frame over a walk through three rendered rooms at tiny widths:
// the window wraps (8 views), the rolling map evicts (a 2 m radius), the head's pruning budget
// binds, and the walk pauses in every room (frames whose voxel set does not change, where the
// incremental pipeline keeps the backbone's rows). Every frame gives the same boxes (labels;
// box parameters and scores within 1e-4 relative) and the same fused levels, row for row by
// coordinate; for the grounder the same fused levels and visual tokens.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <vector>

#include "embodied/model/model_file.h"
#include "embodied/perception/answer_compare.h"
#include "embodied/perception/detector.h"
#include "embodied/perception/grounder.h"
#include "support/vk_fixture.h"
#include "embodied/drivers/synthetic/synthetic_source.h"
#include "embodied/session/frame_input.h"

namespace ep {
namespace {

using perception::FrameInput;

constexpr uint32_t kWidth = 160, kHeight = 120, kFrames = 104, kWindow = 8;
constexpr float kRadius = 2.0f;

std::string tiny(const char* name) { return std::string(EP_TINY_MODEL_DIR) + "/" + name; }

// The walk's frames, rendered on demand.
class Walk {
 public:
  Walk() : source_("synthetic:?rooms=3", options()) {}
  Status open() {
    EP_RETURN_IF_ERROR(source_.open(drivers::FrameCapacities{kWidth, kHeight, kWidth, kHeight, 0}));
    EP_ASSIGN_OR_RETURN(frame_, drivers::Frame::allocate(source_.info().capacities()));
    return Status::ok();
  }
  Expected<FrameInput> next() {
    EP_RETURN_IF_ERROR(source_.next(frame_, std::chrono::milliseconds(1000)));
    return session::to_frame_input(frame_);
  }

 private:
  static drivers::SyntheticOptions options() {
    drivers::SyntheticOptions o;
    o.frames = kFrames;
    o.width = kWidth;
    o.height = kHeight;
    o.rooms = 3;
    return o;
  }
  drivers::SyntheticSource source_;
  drivers::Frame frame_;
};

perception::FrameCapacities capacities() {
  perception::FrameCapacities cap;
  cap.window_views = kWindow;
  cap.image_width = cap.depth_width = kWidth;
  cap.image_height = cap.depth_height = kHeight;
  cap.points_per_frame = 1500;
  cap.voxels = 20000;
  cap.surface_m2 = 40.f;
  return cap;
}

// Rows keyed by coordinate: the same coordinates on both sides, features within tolerance.
void expect_same_rows(const std::vector<int32_t>& ca, const std::vector<float>& fa, const std::vector<int32_t>& cb,
                      const std::vector<float>& fb, uint32_t channels, const std::string& where) {
  ASSERT_EQ(ca.size(), cb.size()) << where << ": row counts differ";
  std::map<std::array<int32_t, 3>, size_t> rows_b;
  for (size_t r = 0; r < cb.size() / 3; ++r) rows_b[{cb[r * 3], cb[r * 3 + 1], cb[r * 3 + 2]}] = r;
  double worst = 0;
  for (size_t r = 0; r < ca.size() / 3; ++r) {
    auto it = rows_b.find({ca[r * 3], ca[r * 3 + 1], ca[r * 3 + 2]});
    ASSERT_TRUE(it != rows_b.end()) << where << ": a coordinate on one side only";
    for (uint32_t c = 0; c < channels; ++c) {
      const double x = fa[r * channels + c], y = fb[it->second * channels + c];
      const double d = std::abs(x - y), tol = 0.0;  // the same sums in the same order: bit-equal
      worst = std::max(worst, d);
      ASSERT_LE(d, tol) << where << ": row " << r << " channel " << c << " (" << x << " vs " << y << ")";
    }
  }
}

class IncrementalExactness : public test::VkTest {
 protected:
  void SetUp() override {
    test::VkTest::SetUp();
    if (!std::filesystem::exists(tiny("detection.epm"))) GTEST_SKIP() << "no tiny models (fixture ep_tiny_models)";
  }
};

TEST_F(IncrementalExactness, DetectorEqualsFullRecomputeEveryFrame) {
  auto model = model::ModelFile::open(tiny("detection.epm"));
  ASSERT_TRUE(model.has_value()) << model.status().message();
  perception::DetectorCapacities cap;
  static_cast<perception::FrameCapacities&>(cap) = capacities();
  cap.head_rows = 30000;
  cap.max_boxes = 4000;
  perception::DetectorOptions opt;
  opt.prune_budget = 1500;
  opt.map_radius = kRadius;
  opt.dump = true;
  auto inc = perception::Detector::create(test::device(), test::kernels(), *model, perception::DetectionMode::kContinuous,
                                          cap, opt);
  ASSERT_TRUE(inc.has_value()) << inc.status().message();
  opt.full_recompute = true;
  auto full = perception::Detector::create(test::device(), test::kernels(), *model, perception::DetectionMode::kContinuous,
                                           cap, opt);
  ASSERT_TRUE(full.has_value()) << full.status().message();
  Walk walk;
  ASSERT_TRUE(walk.open().is_ok());
  uint32_t kept_backbone = 0, binding = 0, with_boxes = 0;
  for (uint32_t i = 0; i < kFrames; ++i) {
    auto f = walk.next();
    ASSERT_TRUE(f.has_value()) << f.status().message();
    ASSERT_TRUE((*inc)->push_frame(*f).is_ok());
    ASSERT_TRUE((*full)->push_frame(*f).is_ok());
    const perception::DetectionResult& a = (*inc)->answer();
    const perception::DetectionResult& b = (*full)->answer();
    const std::string where = "frame " + std::to_string(i);
    const perception::AnswerDifference d = perception::compare_detections(a, b);
    ASSERT_TRUE(d.same) << where << ": box " << d.box << " differs (" << a.boxes.size() << " vs " << b.boxes.size()
                        << " boxes, worst relative difference " << d.worst_rel << ")";
    EXPECT_EQ(a.voxels, b.voxels) << where;
    EXPECT_EQ(a.rows_total, b.rows_total) << where;
    EXPECT_EQ(b.rows_recomputed, b.rows_total) << where << ": the full recompute recomputes every row";
    kept_backbone += a.rows_recomputed < a.rows_total;
    with_boxes += !a.boxes.empty();
    for (uint32_t n : a.head_rows) binding += n == opt.prune_budget;
    auto la = (*inc)->debug_fused_levels();
    auto lb = (*full)->debug_fused_levels();
    ASSERT_TRUE(la.has_value() && lb.has_value());
    for (int l = 0; l < 4; ++l) {
      expect_same_rows((*la)[l].coords, (*la)[l].feats, (*lb)[l].coords, (*lb)[l].feats, (*la)[l].channels,
                       where + " fused level " + std::to_string(l));
      if (HasFatalFailure()) return;
    }
  }
  std::printf("%u frames: %u with boxes, %u levels at the pruning budget, %u keeping the backbone, %llu voxels evicted\n",
              kFrames, with_boxes, binding, kept_backbone, (unsigned long long)(*inc)->counters().voxels_evicted);
  // What the walk had to exercise.
  EXPECT_GT((*inc)->counters().voxels_evicted, 0u) << "the rolling map evicted";
  EXPECT_EQ((*inc)->counters().voxels_evicted, (*full)->counters().voxels_evicted);
  EXPECT_EQ((*inc)->counters().voxel_overflow, 0u);
  EXPECT_GT(kept_backbone, 3u) << "pauses kept the backbone's rows";
  EXPECT_LT((*inc)->counters().full_recomputes, (*full)->counters().full_recomputes);
  EXPECT_EQ((*full)->counters().full_recomputes, kFrames);
  EXPECT_GT(binding, 0u) << "the pruning budget bound";
  EXPECT_GT(with_boxes, kFrames / 4) << "the random tiny model gives boxes on many frames";
}

TEST_F(IncrementalExactness, GrounderSceneStateEqualsFullRecomputeEveryFrame) {
  if (!std::filesystem::exists(tiny("grounding.epm"))) GTEST_SKIP() << "no tiny grounding model";
  auto model = model::ModelFile::open(tiny("grounding.epm"));
  ASSERT_TRUE(model.has_value()) << model.status().message();
  perception::GrounderCapacities cap;
  cap.scene = capacities();
  cap.neck_rows = 30000;
  perception::GrounderOptions opt;
  opt.map_radius = kRadius;
  opt.dump = true;
  auto inc = perception::Grounder::create(test::device(), test::kernels(), *model, perception::DetectionMode::kContinuous,
                                          cap, opt);
  ASSERT_TRUE(inc.has_value()) << inc.status().message();
  opt.full_recompute = true;
  auto full = perception::Grounder::create(test::device(), test::kernels(), *model, perception::DetectionMode::kContinuous,
                                           cap, opt);
  ASSERT_TRUE(full.has_value()) << full.status().message();
  Walk walk;
  ASSERT_TRUE(walk.open().is_ok());
  uint32_t kept_backbone = 0;
  for (uint32_t i = 0; i < kFrames; ++i) {
    auto f = walk.next();
    ASSERT_TRUE(f.has_value()) << f.status().message();
    ASSERT_TRUE((*inc)->push_frame(*f).is_ok());
    ASSERT_TRUE((*full)->push_frame(*f).is_ok());
    const std::string where = "frame " + std::to_string(i);
    EXPECT_EQ((*inc)->visual_tokens(), (*full)->visual_tokens()) << where;
    kept_backbone += (*inc)->scene_rows_recomputed() < (*inc)->scene_rows_total();
    auto sa = (*inc)->debug_scene_state();
    auto sb = (*full)->debug_scene_state();
    ASSERT_TRUE(sa.has_value() && sb.has_value());
    for (int l = 0; l < 8; ++l) {
      expect_same_rows((*sa)[l].coords, (*sa)[l].feats, (*sb)[l].coords, (*sb)[l].feats, (*sa)[l].channels,
                       where + (l < 4 ? " fused level " : " visual tokens of level ") + std::to_string(l % 4));
      if (HasFatalFailure()) return;
    }
  }
  EXPECT_GT((*inc)->counters().voxels_evicted, 0u);
  EXPECT_GT(kept_backbone, 3u);
}

}  // namespace
}  // namespace ep
