// The window of views an incremental pipeline fuses (ops/view_fusion.h): N slots used round
// robin, the new view's slot, the slot whose view leaves the window (continuous mode, once the
// window is full), and the host copy of the parameter block the fusion shaders read. The
// evicted view's parameters move to the extra entry N (the fusion rebuilds instead of subtracting,
// so no shader reads it today).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/ops/view_fusion.h"
#include "embodied/perception/view_geometry.h"

namespace ep::perception {

class ViewWindow {
 public:
  struct Step {
    uint32_t slot = 0;
    uint32_t evict = ops::kNoSlot;  // the slot whose view leaves, or kNoSlot
  };

  // Start-up: N slots, all empty (allocates its tables).
  void init(uint32_t slots);
  uint32_t slots() const { return slots_; }

  // The next view's slot; it evicts the slot's previous view when `evicting` and the window
  // is full.
  Step next(bool evicting) const;
  // Multi-view answers hold at most N views: kCapacityExceeded beyond.
  Status check_room() const;
  // Enters the view in its slot and writes the whole parameter block (ops::view_params_bytes).
  void stage(std::span<uint32_t> params, Step step, const Mat4f& projection, float scale_x, float scale_y, int64_t frame);
  // Counts the staged view as pushed.
  void advance() { ++views_pushed_; }
  // Empties the window (a multi-view answer starts the next one afresh).
  void reset();

  uint32_t views_pushed() const { return views_pushed_; }
  // The source frame of the last view pushed (-1 before any).
  int64_t last_frame() const;

 private:
  uint32_t slots_ = 0;
  std::vector<ops::ViewSlotParams> params_;  // slots + 1 entries
  std::vector<int64_t> frame_;
  uint32_t views_pushed_ = 0;  // since the last reset
};

}  // namespace ep::perception
