// The scratch arrays of one rotated_nms call and where each lies in the caller's workspace
// (rotated_nms.h): the byte layout for a capacity, and the typed pointers carved from it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "embodied/perception/bev_iou.h"
#include "embodied/perception/radix_sort.h"
#include "embodied/perception/rotated_nms.h"

namespace ep::perception::nms_internal {

// Classes are gathered this many at a time: one pass over the score rows reads a cache line
// per candidate and fills this many member lists.
inline constexpr uint32_t kClassBlock = 16;

// Bounds of a box in sweep order, kept together for a sequential scan.
struct SweepBounds {
  double min_x, max_x, min_y, max_y, area;
};

// A class member: its sort key (descending score as an ascending unsigned key) and its row.
using Member = KeyedRow;

// Byte offsets of every scratch array inside the workspace, for one capacity.
struct Layout {
  size_t geometry = 0;    // BevBox[M]
  size_t signature = 0;   // uint64_t[M]: bit (c mod 64) for every class c the row is in
  size_t active = 0;      // uint32_t[M]: rows above the threshold in some class, ascending
  size_t sweep = 0;       // uint32_t[M]: active rows with finite geometry, by min_x
  size_t bounds = 0;      // SweepBounds[M]: their bounds, in the same order
  size_t pair_start = 0;  // uint64_t[M + 1]: first verdict bit of each swept box
  size_t verdicts = 0;    // uint64_t bits, one per pair of the sweep: IoU above the threshold?
  size_t offsets = 0;     // uint64_t[M + 1]: adjacency list starts
  size_t adjacency = 0;   // uint16_t[2P]: each overlapping pair in both rows' lists
  size_t members = 0;     // Member[kClassBlock][M]
  size_t sort_tmp = 0;    // Member[M]
  size_t stamp = 0;       // uint32_t[M]: class + 1 when suppressed in that class
  size_t kept = 0;        // uint32_t[M * C]: kept rows, class after class
  size_t class_end = 0;   // uint32_t[C]: end of each class's run in `kept`
  size_t selection = 0;   // float[M * C]: scores for the output limit
  size_t total = 0;       // bytes, with slack to align the caller's base address
};

Layout layout_for(const NmsCapacity& c);

// Everything one call works on, carved from the workspace.
struct Scratch {
  BevBox* geometry;
  uint64_t* signature;
  uint32_t* active;
  uint32_t* sweep;
  SweepBounds* bounds;
  uint64_t* pair_start;
  uint64_t* verdicts;
  uint64_t* offsets;
  uint16_t* adjacency;
  Member* members;
  Member* sort_tmp;
  uint32_t* stamp;
  uint32_t* kept;
  uint32_t* class_end;
  float* selection;
};

// `memory` holds at least l.total bytes at any address.
Scratch carve(const Layout& l, std::span<std::byte> memory);

}  // namespace ep::perception::nms_internal
