// JPEG and PNG images in and out of caller-owned buffers, without OpenCV's imgcodecs (whose
// closure drags in GDAL, HDF5, poppler and more): libjpeg-turbo's TurboJPEG and libpng.
//
// Decoding is strict: a truncated or corrupt file is refused with kCorruptData and the reason
// (libjpeg's warnings, "premature end of data" among them, are errors here), never returned half
// decoded. The decoded pixels equal OpenCV's imdecode (same libjpeg-turbo, islow DCT, fancy
// upsampling; libpng without gamma or colour transforms). The codec libraries allocate their own
// working memory inside each call; callers that count allocations run them in the codec scope.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

#include "embodied/core/status.h"

namespace ep::io {

enum class ImageFormat : uint8_t { kUnknown, kJpeg, kPng };

struct ImageInfo {
  ImageFormat format = ImageFormat::kUnknown;
  uint32_t width = 0, height = 0;
  int channels = 0;     // as stored: 1 grey, 2 grey+alpha, 3 colour, 4 colour+alpha
  int depth_bits = 8;   // 8 or 16 (PNG); JPEG is always 8
};

// The format from the file's signature bytes.
ImageFormat sniff_image_format(std::span<const uint8_t> bytes);

// Reads the header only (size, channels, bit depth); `what` names the image in messages.
Expected<ImageInfo> read_image_info(std::span<const uint8_t> bytes, const char* what);

// Decodes an 8-bit JPEG or PNG (grey, colour, with or without alpha, palette) to BGR in `dst`
// (width * height * 3 bytes, rows packed). The image must be exactly width x height.
Status decode_bgr8(std::span<const uint8_t> bytes, uint8_t* dst, uint32_t width, uint32_t height, const char* what);

// Decodes a single-channel 16-bit PNG into `dst` (width * height values, host byte order).
Status decode_grey16(std::span<const uint8_t> bytes, uint16_t* dst, uint32_t width, uint32_t height,
                     const char* what);

// Writes an 8-bit BGR image (`stride` bytes per row) or a 16-bit single-channel image as PNG.
// `compression` is zlib's level (0-9).
Status write_png_bgr8(const std::string& path, const uint8_t* bgr, uint32_t width, uint32_t height, size_t stride,
                      int compression = 6);
Status write_png_grey16(const std::string& path, const uint16_t* grey, uint32_t width, uint32_t height,
                        int compression = 6);

}  // namespace ep::io
