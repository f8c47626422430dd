#include "embodied/perception/rotated_nms_workspace.h"

namespace ep::perception::nms_internal {
namespace {

constexpr size_t kAlignment = 64;

size_t align_up(size_t v) { return (v + kAlignment - 1) / kAlignment * kAlignment; }

}  // namespace

Layout layout_for(const NmsCapacity& c) {
  const size_t m = c.max_candidates;
  const size_t mc = m * size_t(c.num_classes);
  const size_t p = size_t(c.max_overlap_pairs);
  Layout l;
  size_t at = 0;
  auto take = [&at](size_t bytes) {
    const size_t here = at;
    at = align_up(at + bytes);
    return here;
  };
  l.geometry = take(m * sizeof(BevBox));
  l.signature = take(m * sizeof(uint64_t));
  l.active = take(m * sizeof(uint32_t));
  l.sweep = take(m * sizeof(uint32_t));
  l.bounds = take(m * sizeof(SweepBounds));
  l.pair_start = take((m + 1) * sizeof(uint64_t));
  const size_t all_pairs = m * (m > 0 ? m - 1 : 0) / 2;
  l.verdicts = take((all_pairs + 63) / 64 * sizeof(uint64_t));
  l.offsets = take((m + 1) * sizeof(uint64_t));
  l.adjacency = take(2 * p * sizeof(uint16_t));
  l.members = take(kClassBlock * m * sizeof(Member));
  l.sort_tmp = take(m * sizeof(Member));
  l.stamp = take(m * sizeof(uint32_t));
  l.kept = take(mc * sizeof(uint32_t));
  l.class_end = take(size_t(c.num_classes) * sizeof(uint32_t));
  l.selection = take(mc * sizeof(float));
  l.total = at + kAlignment;  // slack to align the caller's base address
  return l;
}

Scratch carve(const Layout& l, std::span<std::byte> memory) {
  const uintptr_t raw = reinterpret_cast<uintptr_t>(memory.data());
  std::byte* base = memory.data() + (align_up(raw) - raw);
  auto at = [base](size_t offset) { return static_cast<void*>(base + offset); };
  return Scratch{static_cast<BevBox*>(at(l.geometry)),   static_cast<uint64_t*>(at(l.signature)),
                 static_cast<uint32_t*>(at(l.active)),   static_cast<uint32_t*>(at(l.sweep)),
                 static_cast<SweepBounds*>(at(l.bounds)), static_cast<uint64_t*>(at(l.pair_start)),
                 static_cast<uint64_t*>(at(l.verdicts)), static_cast<uint64_t*>(at(l.offsets)),
                 static_cast<uint16_t*>(at(l.adjacency)), static_cast<Member*>(at(l.members)),
                 static_cast<Member*>(at(l.sort_tmp)),   static_cast<uint32_t*>(at(l.stamp)),
                 static_cast<uint32_t*>(at(l.kept)),     static_cast<uint32_t*>(at(l.class_end)),
                 static_cast<float*>(at(l.selection))};
}

}  // namespace ep::perception::nms_internal
