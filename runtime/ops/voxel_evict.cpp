#include "embodied/ops/voxel_evict.h"

#include <algorithm>

#include "embodied/ops/dispatch_grid.h"
#include "embodied/ops/prefix_scan.h"

namespace ep::ops {
namespace {

constexpr uint32_t kLocal = 64;

struct Push {
  uint32_t row_capacity, room, table_mask;
  uint32_t rows_count, kept_total, before, oldest, evicted, evicted_total, move_rows, new_rows, table_slots, overflow;
  uint32_t points_count, point_capacity;
};

bool within_radius(const std::array<float, 3>& camera, float radius, const float* p) {
  const float dx = p[0] - camera[0], dy = p[1] - camera[1], dz = p[2] - camera[2];
  float d2 = dx * dx + dy * dy;
  d2 = d2 + dz * dz;
  return radius <= 0.f || d2 <= radius * radius;
}

}  // namespace

Status record_voxel_evict(vk::GraphBuilder& g, const VoxelEvictParams& p, vk::View frame, const VoxelTable& table,
                          vk::View coords, vk::View feats, const VoxelEvictScratch& s, vk::View counts,
                          const VoxelEvictCounters& c) {
  if (!p.row_capacity || p.room > p.row_capacity) {
    return Status(StatusCode::kInvalidArgument, "voxel evict: the room must be within a positive capacity");
  }
  if (table.slots == 0 || (table.slots & (table.slots - 1))) {
    return Status(StatusCode::kInvalidArgument, "voxel evict: table slots must be a power of two");
  }
  Push push{};
  push.row_capacity = p.row_capacity;
  push.room = p.room;
  push.table_mask = table.slots - 1;
  push.rows_count = c.rows;
  push.evicted = c.evicted;
  push.evicted_total = c.evicted_total;
  push.overflow = c.overflow;
  push.kept_total = c.scratch;
  push.before = c.scratch + 1;
  push.oldest = c.scratch + 2;
  push.move_rows = c.scratch + 3;
  push.new_rows = c.scratch + 4;
  push.table_slots = c.scratch + 5;
  const uint32_t words = std::max({c.rows, c.evicted, c.evicted_total, c.overflow, c.scratch + kVoxelEvictScratchCounters - 1}) + 1;
  const uint64_t row_words = uint64_t(p.row_capacity) * 4, row_vec4 = uint64_t(p.row_capacity) * 16;
  const vk::Arg a[] = {
      vk::in(frame, kVoxelEvictFrameBytes),
      vk::inout(coords, row_vec4),
      vk::inout(feats, row_vec4),
      vk::inout(s.keep, row_words),
      vk::in(s.prefix, row_words),
      vk::inout(s.coords, row_vec4),
      vk::inout(s.feats, row_vec4),
      vk::inout(table.keys, VoxelTable::key_bytes(table.slots)),
      vk::inout(table.vals, VoxelTable::word_bytes(table.slots)),
      vk::inout(table.rows, VoxelTable::word_bytes(table.slots)),
      vk::inout(counts, uint64_t(words) * 4),
      vk::in(frame, kVoxelEvictFrameBytes),  // points: unused here
  };
  auto args = [&](uint32_t count_index, uint32_t capacity, const char* name) -> Expected<vk::View> {
    vk::View v = g.tensor(name, 12, vk::MemoryCategory::kActivations);
    EP_RETURN_IF_ERROR(record_indirect_args(g, counts, count_index, kLocal, capacity, v));
    return v;
  };
  EP_ASSIGN_OR_RETURN(vk::View rows_args, args(c.rows, p.row_capacity, "evict flag args"));
  EP_RETURN_IF_ERROR(g.dispatch_indirect("voxel_evict", {0}, a, &push, sizeof(push), rows_args.tensor, rows_args.offset));
  EP_RETURN_IF_ERROR(record_prefix_scan(g, p.row_capacity, s.keep, s.prefix, s.scan_blocks, counts, c.rows, push.kept_total));
  EP_RETURN_IF_ERROR(g.dispatch("voxel_evict", {1}, a, &push, sizeof(push), {1, 1, 1}));
  EP_ASSIGN_OR_RETURN(vk::View move_args, args(push.move_rows, p.row_capacity, "evict move args"));
  EP_ASSIGN_OR_RETURN(vk::View new_args, args(push.new_rows, p.row_capacity, "evict row args"));
  EP_ASSIGN_OR_RETURN(vk::View table_args, args(push.table_slots, table.slots, "evict table args"));
  EP_RETURN_IF_ERROR(g.dispatch_indirect("voxel_evict", {2}, a, &push, sizeof(push), move_args.tensor, move_args.offset));
  EP_RETURN_IF_ERROR(g.dispatch_indirect("voxel_evict", {3}, a, &push, sizeof(push), new_args.tensor, new_args.offset));
  EP_RETURN_IF_ERROR(g.dispatch_indirect("voxel_evict", {4}, a, &push, sizeof(push), table_args.tensor, table_args.offset));
  return g.dispatch_indirect("voxel_evict", {5}, a, &push, sizeof(push), new_args.tensor, new_args.offset);
}

Status record_voxel_cull_points(vk::GraphBuilder& g, vk::View frame, vk::View points, uint32_t point_capacity,
                                vk::View counts, uint32_t points_count) {
  if (!point_capacity) return Status(StatusCode::kInvalidArgument, "voxel cull: zero capacity");
  Push push{};
  push.points_count = points_count;
  push.point_capacity = point_capacity;
  const uint64_t w = uint64_t(points_count + 1) * 4;
  // Only the frame block, the counts and the points are read; the others point at them.
  const vk::Arg a[] = {
      vk::in(frame, kVoxelEvictFrameBytes), vk::in(frame, kVoxelEvictFrameBytes), vk::in(frame, kVoxelEvictFrameBytes),
      vk::in(frame, kVoxelEvictFrameBytes), vk::in(frame, kVoxelEvictFrameBytes), vk::in(frame, kVoxelEvictFrameBytes),
      vk::in(frame, kVoxelEvictFrameBytes), vk::in(frame, kVoxelEvictFrameBytes), vk::in(frame, kVoxelEvictFrameBytes),
      vk::in(frame, kVoxelEvictFrameBytes), vk::in(counts, w),
      vk::inout(points, uint64_t(point_capacity) * 16),
  };
  vk::View args = g.tensor("cull args", 12, vk::MemoryCategory::kActivations);
  EP_RETURN_IF_ERROR(record_indirect_args(g, counts, points_count, kLocal, point_capacity, args));
  return g.dispatch_indirect("voxel_evict", {6}, a, &push, sizeof(push), args.tensor, args.offset);
}

void voxel_cull_points_reference(const std::array<float, 3>& camera, float radius, float* pts, uint32_t n) {
  for (uint32_t i = 0; i < n; ++i) pts[i * 4 + 3] = within_radius(camera, radius, pts + size_t(i) * 4) ? 0.f : 1.f;
}

uint32_t voxel_evict_reference(const std::array<float, 3>& camera, float radius, uint32_t room, VoxelSetReference* set) {
  const size_t n = set->coords.size();
  std::vector<bool> keep(n);
  size_t kept = 0;
  for (size_t i = 0; i < n; ++i) {
    keep[i] = within_radius(camera, radius, set->feats[i].data());
    kept += keep[i];
  }
  size_t oldest = kept > room ? kept - room : 0;  // the first kept rows go for room
  VoxelSetReference out;
  for (size_t i = 0; i < n; ++i) {
    if (!keep[i]) continue;
    if (oldest) {
      --oldest;
      continue;
    }
    out.coords.push_back(set->coords[i]);
    out.feats.push_back(set->feats[i]);
  }
  const uint32_t evicted = static_cast<uint32_t>(n - out.coords.size());
  *set = std::move(out);
  return evicted;
}

}  // namespace ep::ops
