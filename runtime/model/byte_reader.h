// Bounds-checked little-endian reads from an untrusted byte span: every read says whether it
// fitted, so parsers never index past the end.
#pragma once

#include <bit>
#include <cstdint>
#include <type_traits>
#include <cstring>
#include <span>
#include <string_view>

namespace ep::model {

class ByteReader {
 public:
  explicit ByteReader(std::span<const uint8_t> bytes) : bytes_(bytes) {}

  size_t position() const { return pos_; }
  size_t remaining() const { return bytes_.size() - pos_; }

  template <typename T>
  bool read(T* out) {
    static_assert(std::is_trivially_copyable_v<T>);
    if (remaining() < sizeof(T)) return false;
    std::memcpy(out, bytes_.data() + pos_, sizeof(T));  // the format is little-endian, like the hosts
    pos_ += sizeof(T);
    return true;
  }
  bool read_bytes(size_t n, std::span<const uint8_t>* out) {
    if (remaining() < n) return false;
    *out = bytes_.subspan(pos_, n);
    pos_ += n;
    return true;
  }
  bool read_text(size_t n, std::string_view* out) {
    std::span<const uint8_t> b;
    if (!read_bytes(n, &b)) return false;
    *out = std::string_view(reinterpret_cast<const char*>(b.data()), b.size());
    return true;
  }

 private:
  std::span<const uint8_t> bytes_;
  size_t pos_ = 0;
};

static_assert(std::endian::native == std::endian::little, "the model file format is little-endian");

}  // namespace ep::model
