// Standard base64 (RFC 4648, '+' '/' and '=' padding) into a caller buffer, no heap.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

namespace ep::io {

constexpr size_t base64_size(size_t bytes) { return (bytes + 2) / 3 * 4; }

// Writes base64_size(in.size()) characters; returns that count, or 0 when `out` is too small.
size_t base64_encode(std::span<const uint8_t> in, std::span<char> out);

}  // namespace ep::io
