// Stable LSD radix sort of (key, id) pairs by a 32-bit unsigned key, for the per-class candidate
// order of rotated_nms.h. Sorts in place or into the caller's scratch buffer; allocates nothing.
#pragma once

#include <cstdint>

namespace ep::perception {

// An element to sort: its key (ascending order) and whatever row it stands for.
struct KeyedRow {
  uint32_t key;
  uint32_t id;
};

// Stable LSD radix sort by key, 8 bits a pass; passes where every key has the same byte are
// skipped. `tmp` holds at least n elements. Returns the buffer holding the result (data or tmp).
KeyedRow* radix_sort(KeyedRow* data, KeyedRow* tmp, uint32_t n);

}  // namespace ep::perception
