// EmbodiedScan's isomorphic point/image fusion on the device, incremental over a window of
// views (shaders/view_fusion.comp): per sparse row, the running sum of nearest samples of the
// views at the row's min corner and the number of strictly valid views; when a view leaves the
// window the rows it touched are rebuilt from the views that remain, in slot order (bit-equal
// to a full recompute); the fused row is [sparse, sum / count]. With `centres` the rows are
// given points instead (the occupancy grid's cell centres, the same projection and averaging),
// and the result can go to the channel planes of a dense volume. The window's maps are one
// tensor, so a frame costs the same dispatches whatever the window length.
//
// The per-frame parameter block (host-written, uint32 words): word 0 the new view's slot, word
// 1 the evicted slot (kNoSlot for none), word 2 the entry with the evicted view's parameters,
// word 3 reserved; then per entry 20 words: active flag, the 4x4 projection K_c inv(A T_v)
// row-major (float bits), the x and y scale factors (480 / image width, 480 / image height),
// one reserved word. There are slots + 1 entries: entry `slots` holds the evicted view, whose
// slot entry already describes the new view.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/ops/kernel_map.h"
#include "embodied/vk/graph.h"

namespace ep::ops {

constexpr uint32_t kNoSlot = 0xFFFFFFFFu;
constexpr uint32_t kViewParamsHeader = 4, kViewParamsSlotWords = 20;
inline uint64_t view_params_bytes(uint32_t slots) {
  return uint64_t(kViewParamsHeader + (slots + 1) * kViewParamsSlotWords) * 4;
}

struct ViewSlotParams {
  bool active = false;
  std::array<float, 16> projection{};  // row-major
  float scale_x = 1.f, scale_y = 1.f;
};
// `evicted_entry`: the entry holding the evicted view's parameters (normally `slots`).
void write_view_params_header(std::span<uint32_t> params, uint32_t new_slot, uint32_t evict_slot,
                              uint32_t evicted_entry = kNoSlot);
void write_view_params_slot(std::span<uint32_t> params, uint32_t slot, const ViewSlotParams& v);

struct ViewFusionLevel {
  uint32_t channels = 0;            // image channels of this level
  uint32_t map_h = 0, map_w = 0;    // the level's feature map size
  uint32_t capacity = 0;            // sparse rows
  uint32_t rows_count = 0;          // counts[] slot: rows this frame
  uint32_t old_rows_count = 0;      // counts[] slot: rows that existed before this frame
  float voxel_size = 0.01f;
  float input_size = 480.f;
  bool centres = false;             // coords are float xyz points (vec4 rows), not voxel coords
  uint64_t map_bytes() const { return uint64_t((channels + 3) / 4) * map_h * map_w * 16; }
};

// The window of a level: the maps of `slots` views in one tensor, [slots][C4][H][W] vec4, read
// through one texel view and written (the new view's slot) through one storage texel view.
inline uint64_t view_window_bytes(const ViewFusionLevel& l, uint32_t slots) { return uint64_t(slots) * l.map_bytes(); }

// The frame's update of the sums and counts (MODE 1), one dispatch whatever the window length:
// the rows that existed before the frame (below counts[old_rows_count], or with `fresh`, a word
// per row, those not flagged 1) gain the new view (params[0]); on a frame whose view left the
// window (params[1]) they are cleared and rebuilt from every active view in slot order, as are
// the new rows on every frame. Record it after the window store.
Status record_view_fusion(vk::GraphBuilder& g, const ViewFusionLevel& l, uint32_t slots, vk::View coords,
                          vk::View window, vk::View sums, vk::View views, vk::View params, vk::View counts,
                          vk::View fresh = {});
// fused [rows][C4s + C4] = [sparse, sums / views].
Status record_view_fusion_concat(vk::GraphBuilder& g, const ViewFusionLevel& l, uint32_t sparse_channels,
                                 vk::View sparse, vk::View sums, vk::View views, vk::View fused, vk::View counts);

// volume[ch][r] = sums / views (0 where views is 0) for the image channels, in channel planes of
// `capacity` rows: the first c4(channels) planes of a C4 volume whose cells are the rows.
Status record_view_fusion_volume(vk::GraphBuilder& g, const ViewFusionLevel& l, vk::View sums, vk::View views,
                                 vk::View volume, vk::View counts);

// Copies `latest` into the window slot the parameter block names as the new view's (params[0];
// nothing for kNoSlot): one dispatch, the slot is chosen on the device.
Status record_window_store(vk::GraphBuilder& g, const ViewFusionLevel& l, uint32_t slots, vk::View latest,
                           vk::View window, vk::View params);

// Batch reference over views (maps in C4 layout per view).
struct ViewReference {
  const float* map_c4;  // [C4][H][W][4]
  ViewSlotParams params;
};
void view_fusion_reference(const ViewFusionLevel& l, const std::vector<Coord>& coords, std::span<const ViewReference> views,
                           std::vector<float>* feats, std::vector<uint32_t>* counts);
// The same at given points (feats [points][channels]).
void view_fusion_reference_points(const ViewFusionLevel& l, const std::vector<std::array<float, 3>>& points,
                                  std::span<const ViewReference> views, std::vector<float>* feats,
                                  std::vector<uint32_t>* counts);

}  // namespace ep::ops
