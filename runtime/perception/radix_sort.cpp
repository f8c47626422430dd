#include "embodied/perception/radix_sort.h"

#include <type_traits>
#include <utility>

namespace ep::perception {
namespace {

// One stable counting pass over the byte of the key at `shift`; h holds the byte's histogram.
template <int shift>
void radix_pass(const KeyedRow* src, KeyedRow* dst, uint32_t n, uint32_t* h) {
  uint32_t start = 0;
  for (int b = 0; b < 256; ++b) {
    const uint32_t count = h[b];
    h[b] = start;
    start += count;
  }
  for (uint32_t i = 0; i < n; ++i) dst[h[(src[i].key >> shift) & 0xff]++] = src[i];
}

}  // namespace

KeyedRow* radix_sort(KeyedRow* data, KeyedRow* tmp, uint32_t n) {
  if (n == 0) return data;
  uint32_t histogram[4][256] = {};
  for (uint32_t i = 0; i < n; ++i) {
    const uint32_t k = data[i].key;
    ++histogram[0][k & 0xff];
    ++histogram[1][(k >> 8) & 0xff];
    ++histogram[2][(k >> 16) & 0xff];
    ++histogram[3][k >> 24];
  }
  KeyedRow* src = data;
  KeyedRow* dst = tmp;
  auto pass = [&](auto shift_constant) {
    constexpr int shift = decltype(shift_constant)::value;
    uint32_t* h = histogram[shift / 8];
    if (h[(src[0].key >> shift) & 0xff] == n) return;
    radix_pass<shift>(src, dst, n, h);
    std::swap(src, dst);
  };
  pass(std::integral_constant<int, 0>{});
  pass(std::integral_constant<int, 8>{});
  pass(std::integral_constant<int, 16>{});
  pass(std::integral_constant<int, 24>{});
  return src;
}

}  // namespace ep::perception
