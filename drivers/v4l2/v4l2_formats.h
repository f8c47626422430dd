// Pixel formats the V4L2 driver negotiates, and the conversion of colour formats to BGR24 by
// libv4lconvert (depth formats Z16 / Y16 are 16-bit units passed through unchanged).
#pragma once

#include <linux/videodev2.h>

#include <cstdint>
#include <span>

#include "embodied/core/status.h"
#include "embodied/drivers/v4l2/v4l2_io.h"

struct v4lconvert_data;

namespace ep::drivers::v4l2 {

#ifndef V4L2_PIX_FMT_Z16
#define V4L2_PIX_FMT_Z16 v4l2_fourcc('Z', '1', '6', ' ')
#endif

// Preference order when the URI names no format.
inline constexpr uint32_t kColourFormats[] = {V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_UYVY, V4L2_PIX_FMT_RGB24,
                                              V4L2_PIX_FMT_BGR24, V4L2_PIX_FMT_MJPEG, V4L2_PIX_FMT_JPEG};
inline constexpr uint32_t kDepthFormats[] = {V4L2_PIX_FMT_Z16, V4L2_PIX_FMT_Y16};

bool is_depth_format(uint32_t fourcc);
bool is_compressed_format(uint32_t fourcc);
// "YUYV" etc. into buf (at least 5 bytes).
const char* fourcc_name(uint32_t fourcc, char* buf);
// "YUYV", "MJPG", "Z16", ... -> fourcc; 0 if unknown.
uint32_t parse_fourcc(const char* name);

// Converts one captured colour image to tightly packed BGR24 with libv4lconvert.
class ColourConverter {
 public:
  ColourConverter() = default;
  ~ColourConverter();
  ColourConverter(const ColourConverter&) = delete;
  ColourConverter& operator=(const ColourConverter&) = delete;

  // Start-up (and reconnect): binds libv4lconvert to the device through the I/O seam.
  Status create(V4l2Io& io, int fd);
  void destroy();
  // src_format: the negotiated capture format. dst: width*height*3 bytes.
  Status convert(const v4l2_pix_format& src_format, std::span<const uint8_t> src, uint8_t* dst, size_t dst_bytes);

 private:
  v4lconvert_data* data_ = nullptr;
  V4l2Io* io_ = nullptr;
};

}  // namespace ep::drivers::v4l2
