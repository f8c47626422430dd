// Reading image files of recorded sequences into fixed buffers and decoding them in place.
//
// File bytes go into a FileBuffer sized once at open (the largest file of the sequence); the
// decoder (OpenCV imgcodecs) output is copied into the Frame's buffers. Decoding runs inside
// alloc::ScopeGuard(kCodec): libjpeg/libpng's own allocations are reported as codec ones.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "embodied/core/status.h"

namespace ep::drivers {

class FileBuffer {
 public:
  Status reserve(size_t bytes);  // start-up only
  size_t capacity() const { return capacity_; }
  // Reads a whole file; kCapacityExceeded when it is larger than the buffer.
  Status read(const std::string& path);
  std::span<const uint8_t> bytes() const { return {data_.get(), size_}; }

 private:
  std::unique_ptr<uint8_t[]> data_;
  size_t capacity_ = 0;
  size_t size_ = 0;
};

// Size of a file in bytes, or kNotFound.
Expected<size_t> file_size(const std::string& path);

struct ImageShape {
  uint32_t width = 0, height = 0;
  int channels = 0;
  int depth_bits = 8;
};
// Decodes a whole image once to learn its shape (start-up only: allocates).
Expected<ImageShape> probe_image(const std::string& path);

// Decodes 8-bit colour (any channel count, converted to BGR) into dst (width*height*3 bytes).
// The image must be exactly width x height. `what` names the frame in messages.
Status decode_colour(std::span<const uint8_t> bytes, uint8_t* dst, uint32_t width, uint32_t height,
                     const char* what);
// Decodes a single-channel 16-bit image into dst (width*height).
Status decode_depth16(std::span<const uint8_t> bytes, uint16_t* dst, uint32_t width, uint32_t height,
                      const char* what);

}  // namespace ep::drivers
