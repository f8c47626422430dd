#include "embodied/perception/rotated_nms.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>

#include "embodied/perception/bev_iou.h"
#include "embodied/perception/box_decode.h"
#include "embodied/perception/radix_sort.h"
#include "embodied/perception/rotated_nms_workspace.h"

namespace ep::perception {
namespace {

using namespace nms_internal;

// Ascending unsigned key for descending float order; +0 and -0 tie, as they compare equal.
uint32_t descending_key(float v) {
  if (v == 0.0f) v = 0.0f;
  const uint32_t bits = std::bit_cast<uint32_t>(v);
  const uint32_t ascending = (bits & 0x80000000u) ? ~bits : (bits | 0x80000000u);
  return ~ascending;
}

class Nms {
 public:
  Nms(const NmsCandidates& in, const NmsOptions& options, const NmsCapacity& capacity, Scratch s)
      : in_(in), options_(options), capacity_(capacity), s_(s),
        m_(uint32_t(in.boxes.size() / kBoxDims)), c_(in.num_classes) {}

  NmsSummary run(const NmsOutput& out) {
    find_active_rows();
    build_geometry();
    prepare_sweep();
    const uint64_t pairs = judge_pairs();
    summary_.overlap_pairs = pairs;
    const bool pairs_fit = pairs <= capacity_.max_overlap_pairs;
    if (pairs_fit) build_adjacency();
    summary_.pair_capacity_exceeded = !pairs_fit;
    std::memset(s_.stamp, 0, size_t(m_) * sizeof(uint32_t));
    uint32_t kept = 0;
    for (uint32_t c0 = 0; c0 < c_; c0 += kClassBlock) {
      const uint32_t block = std::min(kClassBlock, c_ - c0);
      uint32_t counts[kClassBlock] = {};
      gather_members(c0, block, counts);
      for (uint32_t k = 0; k < block; ++k) {
        Member* sorted = radix_sort(members(k), s_.sort_tmp, counts[k]);
        const uint32_t tag = c0 + k + 1;
        kept = pairs_fit ? greedy_with_adjacency(sorted, counts[k], tag, kept)
                         : greedy_computing_ious(sorted, counts[k], tag, kept);
        s_.class_end[c0 + k] = kept;
      }
    }
    write_output(kept, out);
    return summary_;
  }

 private:
  float score(uint32_t row, uint32_t c) const { return in_.scores[size_t(row) * c_ + c]; }
  Member* members(uint32_t k) const { return s_.members + size_t(k) * capacity_.max_candidates; }

  void find_active_rows() {
    const float thr = options_.score_thr;
    uint32_t n = 0;
    for (uint32_t row = 0; row < m_; ++row) {
      const float* r = in_.scores.data() + size_t(row) * c_;
      uint64_t signature = 0;
      for (uint32_t c = 0; c < c_; ++c) {
        if (r[c] > thr) signature |= uint64_t(1) << (c & 63);
      }
      s_.signature[row] = signature;
      if (signature != 0) s_.active[n++] = row;
    }
    active_ = n;
    summary_.active_candidates = n;
  }

  void build_geometry() {
    for (uint32_t a = 0; a < active_; ++a) {
      const uint32_t row = s_.active[a];
      const float* b = in_.boxes.data() + size_t(row) * kBoxDims;
      s_.geometry[row] = make_bev_box({b[0], b[1], b[3], b[4], b[6]});
    }
  }

  bool overlaps(uint32_t i, uint32_t j) {
    const uint32_t lo = std::min(i, j), hi = std::max(i, j);
    const BevThresholdTest t = bev_iou_above(s_.geometry[lo], s_.geometry[hi], options_.iou_thr);
    summary_.iou_evaluations += t.exact;
    return t.above;
  }

  // The active rows with finite geometry, sorted by min_x, with their bounds side by side so
  // that the sweep reads memory in order.
  void prepare_sweep() {
    uint32_t n = 0;
    double max_size = 0;
    for (uint32_t a = 0; a < active_; ++a) {
      const uint32_t row = s_.active[a];
      if (!s_.geometry[row].finite) continue;
      s_.sweep[n++] = row;
      max_size = std::max(max_size, s_.geometry[row].max_size);
    }
    const BevBox* g = s_.geometry;
    std::sort(s_.sweep, s_.sweep + n, [g](uint32_t i, uint32_t j) {
      return g[i].min_x < g[j].min_x || (g[i].min_x == g[j].min_x && i < j);
    });
    for (uint32_t a = 0; a < n; ++a) {
      const BevBox& b = g[s_.sweep[a]];
      s_.bounds[a] = SweepBounds{b.min_x, b.max_x, b.min_y, b.max_y, b.area};
    }
    swept_ = n;
    // Boxes whose bounds are more than 2 tol apart have an empty clipped intersection; tol is
    // at most 1e-9 (1 + max_size) for any pair.
    sweep_reach_ = 4 * 1e-9 * (1 + max_size);
  }

  // A first, cheap IoU bound from the world bounds alone. The clipped polygon lies in the
  // clipped box (area `clipped_area`) and within 2 tol of the bounds of both.
  bool bounds_may_exceed(const SweepBounds& p, const SweepBounds& q, double clipped_area) const {
    const double grow = sweep_reach_;
    const double ox = std::min(p.max_x, q.max_x) - std::max(p.min_x, q.min_x) + grow;
    const double oy = std::min(p.max_y, q.max_y) - std::max(p.min_y, q.min_y) + grow;
    const double inter = std::min(clipped_area * (1 + 1e-9), ox * oy);
    return inter / std::max(p.area + q.area - inter, 1e-8) * (1 + 1e-9) > options_.iou_thr;
  }

  // First pass. For each box a in sweep order, every later box b whose x range can still meet
  // it gets one verdict bit (IoU > iou_thr), in order; pair_start[a] is a's first bit. The
  // exact IoU runs only after the y ranges, the class signatures and the IoU bound allow it.
  // Counts each row's overlaps into offsets[row + 1]; returns the number of overlapping pairs,
  // or stops at one more than the workspace holds.
  uint64_t judge_pairs() {
    uint64_t* degree = s_.offsets + 1;
    std::memset(s_.offsets, 0, (size_t(m_) + 1) * sizeof(uint64_t));
    const SweepBounds* w = s_.bounds;
    const double reach = sweep_reach_;
    uint64_t bit = 0, pairs = 0;
    for (uint32_t a = 0; a < swept_; ++a) {
      s_.pair_start[a] = bit;
      const uint32_t i = s_.sweep[a];
      const double end_x = w[a].max_x + reach;
      const double low_y = w[a].min_y - reach, high_y = w[a].max_y + reach;
      for (uint32_t b = a + 1; b < swept_ && w[b].min_x <= end_x; ++b, ++bit) {
        uint64_t& word = s_.verdicts[bit >> 6];
        if ((bit & 63) == 0) word = 0;
        if (w[b].min_y > high_y || w[b].max_y < low_y) continue;
        const uint32_t j = s_.sweep[b];
        if ((s_.signature[i] & s_.signature[j]) == 0) continue;
        if (!bounds_may_exceed(w[a], w[b], i < j ? w[a].area : w[b].area)) continue;
        if (!overlaps(i, j)) continue;
        word |= uint64_t(1) << (bit & 63);
        ++degree[i];
        ++degree[j];
        if (++pairs > capacity_.max_overlap_pairs) return pairs;  // the per-class path takes over
      }
    }
    s_.pair_start[swept_] = bit;
    return pairs;
  }

  // Second pass: only the set verdict bits are visited; each overlapping pair is written into
  // both rows' lists, each list filled from its end so that offsets[row] finishes at its start.
  void build_adjacency() {
    uint64_t* off = s_.offsets;
    for (uint32_t row = 0; row < m_; ++row) off[row + 1] += off[row];
    for (uint32_t row = 0; row < m_; ++row) off[row] = off[row + 1];
    for (uint32_t a = 0; a < swept_; ++a) {
      const uint64_t first = s_.pair_start[a], end = s_.pair_start[a + 1];
      const uint32_t i = s_.sweep[a];
      for (uint64_t word_at = first & ~uint64_t(63); word_at < end; word_at += 64) {
        uint64_t word = s_.verdicts[word_at >> 6];
        if (word_at < first) word &= ~uint64_t(0) << (first - word_at);
        if (end - word_at < 64) word &= (uint64_t(1) << (end - word_at)) - 1;
        while (word != 0) {
          const uint64_t bit = word_at + uint64_t(std::countr_zero(word));
          word &= word - 1;
          const uint32_t j = s_.sweep[a + 1 + (bit - first)];
          s_.adjacency[--off[i]] = uint16_t(j);
          s_.adjacency[--off[j]] = uint16_t(i);
        }
      }
    }
  }

  // Appends without a branch: each member slot is written, and kept when the score passes.
  void gather_members(uint32_t c0, uint32_t block, uint32_t* counts) {
    const float thr = options_.score_thr;
    Member* lists[kClassBlock];
    uint32_t n[kClassBlock] = {};
    for (uint32_t k = 0; k < block; ++k) lists[k] = members(k);
    for (uint32_t a = 0; a < active_; ++a) {
      const uint32_t row = s_.active[a];
      const float* r = in_.scores.data() + size_t(row) * c_ + c0;
      for (uint32_t k = 0; k < block; ++k) {
        lists[k][n[k]] = Member{descending_key(r[k]), row};
        n[k] += r[k] > thr;
      }
    }
    for (uint32_t k = 0; k < block; ++k) counts[k] = n[k];
  }

  // A kept box marks every box it overlaps as suppressed in this class. Marks on boxes outside
  // the class, or already suppressed, change nothing; a kept earlier box cannot be among them
  // (it would have marked this one).
  uint32_t greedy_with_adjacency(const Member* sorted, uint32_t n, uint32_t tag, uint32_t kept) {
    for (uint32_t a = 0; a < n; ++a) {
      const uint32_t i = sorted[a].id;
      if (s_.stamp[i] == tag) continue;
      s_.kept[kept++] = i;
      for (uint64_t e = s_.offsets[i]; e < s_.offsets[i + 1]; ++e) s_.stamp[s_.adjacency[e]] = tag;
    }
    return kept;
  }

  // The same greedy pass when the pairs did not fit: IoUs are computed against later members.
  uint32_t greedy_computing_ious(const Member* sorted, uint32_t n, uint32_t tag, uint32_t kept) {
    for (uint32_t a = 0; a < n; ++a) {
      const uint32_t i = sorted[a].id;
      if (s_.stamp[i] == tag) continue;
      s_.kept[kept++] = i;
      if (!s_.geometry[i].finite) continue;
      for (uint32_t b = a + 1; b < n; ++b) {
        const uint32_t j = sorted[b].id;
        if (s_.stamp[j] == tag) continue;
        if (overlaps(i, j)) s_.stamp[j] = tag;
      }
    }
    return kept;
  }

  void write_output(uint32_t kept, const NmsOutput& out) {
    const uint64_t limit = std::min<uint64_t>(options_.max_output_boxes, out.labels.size());
    // Past the limit, keep the highest scores: those above the limit-th score t, and of those
    // equal to t the earliest in output order.
    float t = 0;
    uint64_t equal_allowed = 0;
    const bool limited = kept > limit;
    if (limited && limit > 0) {
      uint32_t position = 0;
      for (uint32_t c = 0; c < c_; ++c) {
        for (; position < s_.class_end[c]; ++position) s_.selection[position] = score(s_.kept[position], c);
      }
      std::nth_element(s_.selection, s_.selection + (limit - 1), s_.selection + kept,
                       [](float x, float y) { return x > y; });
      t = s_.selection[limit - 1];
      uint64_t greater = 0;
      for (uint32_t k = 0; k < kept; ++k) greater += s_.selection[k] > t;
      equal_allowed = limit - greater;
    }
    uint32_t written = 0;
    uint32_t position = 0;
    for (uint32_t c = 0; c < c_; ++c) {
      for (; position < s_.class_end[c]; ++position) {
        const uint32_t row = s_.kept[position];
        const float v = score(row, c);
        if (limited) {
          if (limit == 0) continue;
          if (!(v > t)) {
            if (v != t || equal_allowed == 0) continue;
            --equal_allowed;
          }
        }
        write_box(out, written++, row, c, v);
      }
    }
    summary_.boxes = written;
    summary_.dropped = kept - written;
  }

  void write_box(const NmsOutput& out, uint32_t at, uint32_t row, uint32_t c, float v) const {
    const float* b = in_.boxes.data() + size_t(row) * kBoxDims;
    float* o = out.boxes.data() + size_t(at) * kBoxDims;
    for (int k = 0; k < 7; ++k) o[k] = b[k];
    o[7] = options_.keep_pitch_roll ? b[7] : 0.0f;
    o[8] = options_.keep_pitch_roll ? b[8] : 0.0f;
    out.labels[at] = c;
    out.scores[at] = v;
    if (!out.candidates.empty()) out.candidates[at] = row;
  }

  const NmsCandidates& in_;
  const NmsOptions& options_;
  const NmsCapacity& capacity_;
  Scratch s_;
  uint32_t m_;
  uint32_t c_;
  uint32_t active_ = 0;
  uint32_t swept_ = 0;
  double sweep_reach_ = 0;
  NmsSummary summary_;
};

Status check_arguments(const NmsCandidates& in, const NmsOptions& options,
                       const NmsWorkspace& ws, const NmsOutput& out) {
  const size_t m = in.boxes.size() / kBoxDims;
  if (in.boxes.size() != m * kBoxDims || in.scores.size() != m * size_t(in.num_classes)) {
    return Status::error(StatusCode::kInvalidArgument,
                         "rotated_nms: %zu box floats and %zu scores are not M x 9 and M x %u",
                         in.boxes.size(), in.scores.size(), in.num_classes);
  }
  if (!std::isfinite(options.iou_thr) || options.iou_thr < 0) {
    return Status::error(StatusCode::kInvalidArgument, "rotated_nms: iou_thr %g is not finite and >= 0",
                         options.iou_thr);
  }
  const size_t capacity = out.labels.size();
  if (out.boxes.size() != capacity * kBoxDims || out.scores.size() != capacity ||
      (!out.candidates.empty() && out.candidates.size() != capacity)) {
    return Status::error(StatusCode::kInvalidArgument,
                         "rotated_nms: output of %zu labels needs %zu box floats, %zu scores and "
                         "0 or %zu candidate rows (got %zu, %zu, %zu)",
                         capacity, capacity * kBoxDims, capacity, capacity, out.boxes.size(),
                         out.scores.size(), out.candidates.size());
  }
  const NmsCapacity& c = ws.capacity;
  if (m > c.max_candidates || in.num_classes > c.num_classes) {
    return Status::error(StatusCode::kCapacityExceeded,
                         "rotated_nms: %zu candidates x %u classes exceed the workspace's %u x %u",
                         m, in.num_classes, c.max_candidates, c.num_classes);
  }
  if (c.max_candidates > kNmsMaxCandidates) {
    return Status::error(StatusCode::kInvalidArgument,
                         "rotated_nms: capacity of %u candidates is over the %u that 16-bit rows allow",
                         c.max_candidates, kNmsMaxCandidates);
  }
  if (uint64_t(c.max_candidates) * c.num_classes > 0xffffffffull) {
    return Status::error(StatusCode::kInvalidArgument,
                         "rotated_nms: capacity %u x %u is over 2^32 candidate-class entries",
                         c.max_candidates, c.num_classes);
  }
  const size_t need = rotated_nms_workspace_bytes(c);
  if (ws.memory.size() < need) {
    return Status::error(StatusCode::kCapacityExceeded,
                         "rotated_nms: workspace of %zu bytes, %zu needed", ws.memory.size(), need);
  }
  return Status::ok();
}

}  // namespace

NmsCapacity nms_worst_case_capacity(uint32_t max_candidates, uint32_t num_classes) {
  const uint64_t m = max_candidates;
  return NmsCapacity{max_candidates, num_classes, m * (m > 0 ? m - 1 : 0) / 2};
}

size_t rotated_nms_workspace_bytes(const NmsCapacity& capacity) { return layout_for(capacity).total; }

Expected<NmsSummary> rotated_nms(const NmsCandidates& candidates, const NmsOptions& options,
                                 const NmsWorkspace& workspace, const NmsOutput& output) {
  EP_RETURN_IF_ERROR(check_arguments(candidates, options, workspace, output));
  Nms nms(candidates, options, workspace.capacity,
          carve(layout_for(workspace.capacity), workspace.memory));
  return nms.run(output);
}

}  // namespace ep::perception
