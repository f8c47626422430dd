#include "embodied/perception/view_window.h"

#include <algorithm>

namespace ep::perception {

void ViewWindow::init(uint32_t slots) {
  slots_ = slots;
  params_.assign(slots + 1, ops::ViewSlotParams{});
  frame_.assign(slots, -1);
  views_pushed_ = 0;
}

ViewWindow::Step ViewWindow::next(bool evicting) const {
  Step s;
  s.slot = views_pushed_ % slots_;
  s.evict = evicting && views_pushed_ >= slots_ ? s.slot : ops::kNoSlot;
  return s;
}

Status ViewWindow::check_room() const {
  if (views_pushed_ >= slots_) {
    return Status::error(StatusCode::kCapacityExceeded, "more than %u views for one multi-view answer", slots_);
  }
  return Status::ok();
}

void ViewWindow::stage(std::span<uint32_t> params, Step step, const Mat4f& projection, float scale_x, float scale_y,
                       int64_t frame) {
  const uint32_t N = slots_;
  if (step.evict != ops::kNoSlot) params_[N] = params_[step.evict];
  ops::ViewSlotParams& sp = params_[step.slot];
  sp.active = true;
  sp.projection = projection;
  sp.scale_x = scale_x;
  sp.scale_y = scale_y;
  frame_[step.slot] = frame;
  ops::write_view_params_header(params, step.slot, step.evict, step.evict != ops::kNoSlot ? N : ops::kNoSlot);
  for (uint32_t s = 0; s <= N; ++s) ops::write_view_params_slot(params, s, params_[s]);
}

void ViewWindow::reset() {
  views_pushed_ = 0;
  for (auto& p : params_) p.active = false;
}

int64_t ViewWindow::last_frame() const { return views_pushed_ ? frame_[(views_pushed_ - 1) % slots_] : -1; }

}  // namespace ep::perception
