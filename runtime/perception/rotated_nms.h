// Per-class rotated BEV NMS of the detection head (spec 5.5-5.6, the official
// _single_scene_multiclass_nms with mmcv nms3d), with the reference's exact semantics:
//   * for each class c = 0 .. C-1 in ascending order, the candidates with score[c] > score_thr
//     (float32 compare) are ordered by descending score; equal scores keep the lower candidate
//     index first;
//   * greedily, each kept box suppresses every later box of that class whose BEV IoU on
//     (x, y, dx, dy, alpha) is > iou_thr (strict: exactly iou_thr is not suppressed); the IoU
//     is exact (bev_iou.h), with the lower candidate index as the clipped box;
//   * the output lists the kept boxes by class, then by rank, with label c and the class-c score.
//   Boxes are written with 9 columns: cx cy cz dx dy dz alpha and beta = gamma = 0, as the
//   official code truncates to 7 columns and pads; keep_pitch_roll writes the decoded beta and
//   gamma instead (an extension; official outputs and metrics use 0).
//
// Speed: the IoU of a pair does not depend on the class, so the pairs above the threshold are
// found once per call (sweep over x-sorted bounds, an IoU upper bound, then the exact IoU) and
// stored as adjacency lists; each class then needs one radix sort of its members and a greedy
// pass over those lists. If there are more such pairs than the workspace holds, the call stays
// exact but computes IoUs per class instead (slower) and says so in the summary.
//
// Memory: every scratch byte comes from the caller's workspace (rotated_nms_workspace_bytes);
// a call allocates nothing. It is about 8 M C bytes (kept rows and the output limit's scores),
// 4 bytes per overlapping pair held, M^2 / 16 bytes of pair verdicts and ~400 bytes of
// scratch per candidate: 12.6 MB for M = 4000, C = 284 and 250 000 pairs; 43.6 MB with every pair
// held (nms_worst_case_capacity), which never needs the slower path.
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>

#include "embodied/core/status.h"

namespace ep::perception {

// Rows are stored in 16 bits in the pair lists.
inline constexpr uint32_t kNmsMaxCandidates = 65536;

struct NmsCapacity {
  uint32_t max_candidates = 0;     // M <= kNmsMaxCandidates, e.g. nms_pre x levels = 4000
  uint32_t num_classes = 0;        // C, e.g. 284
  uint64_t max_overlap_pairs = 0;  // pairs with IoU > iou_thr held between classes
};

// Every pair can overlap: max_overlap_pairs = M (M - 1) / 2; the per-class fallback never runs.
NmsCapacity nms_worst_case_capacity(uint32_t max_candidates, uint32_t num_classes);

// Bytes of workspace for `capacity` (includes alignment slack; any address will do).
size_t rotated_nms_workspace_bytes(const NmsCapacity& capacity);

struct NmsWorkspace {
  NmsCapacity capacity;
  std::span<std::byte> memory;  // >= rotated_nms_workspace_bytes(capacity)
};

struct NmsCandidates {
  std::span<const float> boxes;   // [M][9]: cx cy cz dx dy dz alpha beta gamma (box_decode.h)
  std::span<const float> scores;  // [M][num_classes], row-major
  uint32_t num_classes = 0;
};

struct NmsOptions {
  float score_thr = 0.01f;  // a class takes a candidate when its score is > score_thr
  double iou_thr = 0.5;     // finite, >= 0
  // The answer keeps at most min(max_output_boxes, output capacity) boxes: the highest scores
  // (ties: the earlier in output order), still in output order. The rest are counted in
  // NmsSummary::dropped, never cut silently.
  uint32_t max_output_boxes = std::numeric_limits<uint32_t>::max();
  bool keep_pitch_roll = false;
};

struct NmsOutput {
  std::span<float> boxes;          // [capacity][9]
  std::span<uint32_t> labels;      // [capacity]
  std::span<float> scores;         // [capacity]
  std::span<uint32_t> candidates;  // [capacity] candidate row of each box, or empty
};

struct NmsSummary {
  uint32_t boxes = 0;              // written to the output
  uint32_t dropped = 0;            // kept by NMS, left out by the output limit
  uint32_t active_candidates = 0;  // above score_thr in at least one class
  uint64_t overlap_pairs = 0;      // pairs with IoU > iou_thr that may share a class; when
                                   // more than the workspace holds, counting stops at one more
  uint64_t iou_evaluations = 0;    // exact IoUs computed
  bool pair_capacity_exceeded = false;  // the per-class fallback ran
};

// kInvalidArgument for inconsistent sizes or options, kCapacityExceeded when M, C or the
// workspace exceed what the workspace was sized for. Candidates whose BEV values are not
// finite are kept or dropped by score alone: they neither suppress nor are suppressed (their
// IoU is NaN, which is not > iou_thr).
Expected<NmsSummary> rotated_nms(const NmsCandidates& candidates, const NmsOptions& options,
                                 const NmsWorkspace& workspace, const NmsOutput& output);

}  // namespace ep::perception
