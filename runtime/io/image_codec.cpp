#include "embodied/io/image_codec.h"

#include <png.h>
#include <turbojpeg.h>

#include <cerrno>
#include <csetjmp>
#include <cstdio>
#include <cstring>

namespace ep::io {
namespace {

constexpr uint8_t kPngSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};

uint32_t big_endian32(const uint8_t* p) { return uint32_t(p[0]) << 24 | uint32_t(p[1]) << 16 | uint32_t(p[2]) << 8 | p[3]; }

// --- PNG --------------------------------------------------------------------------------------
// libpng reports errors by longjmp: the functions that set the jump point hold only plain data.

struct PngState {
  const uint8_t* bytes = nullptr;
  size_t size = 0, at = 0;
  std::FILE* file = nullptr;
  char error[160] = {};
};

void png_on_error(png_structp png, png_const_charp message) {
  auto* s = static_cast<PngState*>(png_get_error_ptr(png));
  std::snprintf(s->error, sizeof s->error, "%s", message);
  png_longjmp(png, 1);
}

// Warnings (an odd ICC profile, an ancillary chunk's CRC) leave the pixels intact.
void png_on_warning(png_structp, png_const_charp) {}

void png_read_memory(png_structp png, png_bytep out, size_t n) {
  auto* s = static_cast<PngState*>(png_get_io_ptr(png));
  if (n > s->size - s->at) png_error(png, "premature end of data (the file is truncated)");
  std::memcpy(out, s->bytes + s->at, n);
  s->at += n;
}

enum class PngTarget : uint8_t { kBgr8, kGrey16 };

// Decodes into dst (rows of width * channels); false with state->error set on any failure.
bool png_decode_rows(png_structp png, png_infop info, PngTarget target, uint8_t* dst, uint32_t width,
                     uint32_t height, PngState* state) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_set_read_fn(png, state, png_read_memory);
  png_read_info(png, info);
  const uint32_t w = png_get_image_width(png, info), h = png_get_image_height(png, info);
  const int bits = png_get_bit_depth(png, info), type = png_get_color_type(png, info);
  if (w != width || h != height) {
    std::snprintf(state->error, sizeof state->error, "the image is %ux%u, %ux%u expected", w, h, width, height);
    return false;
  }
  size_t row_bytes = 0;
  if (target == PngTarget::kGrey16) {
    if (type != PNG_COLOR_TYPE_GRAY || bits != 16) {
      std::snprintf(state->error, sizeof state->error, "one 16-bit grey channel expected (colour type %d, %d bits)",
                    type, bits);
      return false;
    }
    png_set_swap(png);  // PNG stores 16-bit samples big-endian
    row_bytes = size_t(width) * 2;
  } else {
    // The transforms of OpenCV's IMREAD_COLOR: 8 bits, no alpha, palette and grey expanded, BGR.
    if (bits == 16) png_set_strip_16(png);
    png_set_strip_alpha(png);
    if (type == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
    if (!(type & PNG_COLOR_MASK_COLOR) && bits < 8) png_set_expand_gray_1_2_4_to_8(png);
    if (type & PNG_COLOR_MASK_COLOR) png_set_bgr(png);
    else png_set_gray_to_rgb(png);
    row_bytes = size_t(width) * 3;
  }
  const int passes = png_set_interlace_handling(png);
  png_read_update_info(png, info);
  if (png_get_rowbytes(png, info) != row_bytes) {
    std::snprintf(state->error, sizeof state->error, "unexpected row size %zu (want %zu)",
                  size_t(png_get_rowbytes(png, info)), row_bytes);
    return false;
  }
  for (int p = 0; p < passes; ++p)
    for (uint32_t y = 0; y < height; ++y) png_read_row(png, dst + size_t(y) * row_bytes, nullptr);
  png_read_end(png, nullptr);  // the trailer too: a file cut after its pixels is still refused
  return true;
}

Status png_decode(std::span<const uint8_t> bytes, PngTarget target, uint8_t* dst, uint32_t width, uint32_t height,
                  const char* what) {
  PngState state;
  state.bytes = bytes.data();
  state.size = bytes.size();
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &state, png_on_error, png_on_warning);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!png || !info) {
    png_destroy_read_struct(png ? &png : nullptr, nullptr, nullptr);
    return Status::error(StatusCode::kOutOfMemory, "%s: PNG decoder could not start", what);
  }
  const bool ok = png_decode_rows(png, info, target, dst, width, height, &state);
  png_destroy_read_struct(&png, &info, nullptr);
  if (!ok) return Status::error(StatusCode::kCorruptData, "%s: PNG: %s", what, state.error);
  return Status::ok();
}

bool png_encode_rows(png_structp png, png_infop info, const uint8_t* pixels, uint32_t width, uint32_t height,
                     size_t stride, bool grey16, int compression) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_set_IHDR(png, info, width, height, grey16 ? 16 : 8, grey16 ? PNG_COLOR_TYPE_GRAY : PNG_COLOR_TYPE_RGB,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_set_compression_level(png, compression);
  png_write_info(png, info);
  if (grey16) png_set_swap(png);
  else png_set_bgr(png);
  for (uint32_t y = 0; y < height; ++y) png_write_row(png, pixels + size_t(y) * stride);
  png_write_end(png, nullptr);
  return true;
}

Status png_encode(const std::string& path, const uint8_t* pixels, uint32_t width, uint32_t height, size_t stride,
                  bool grey16, int compression) {
  if (!width || !height) return Status::error(StatusCode::kInvalidArgument, "%s: empty image", path.c_str());
  if (compression < 0 || compression > 9)
    return Status::error(StatusCode::kInvalidArgument, "PNG compression %d is not in 0..9", compression);
  PngState state;
  state.file = std::fopen(path.c_str(), "wb");
  if (!state.file) return Status::error(StatusCode::kIoError, "cannot write '%s': %s", path.c_str(), std::strerror(errno));
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &state, png_on_error, png_on_warning);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  bool ok = png && info;
  if (ok) {
    png_init_io(png, state.file);
    ok = png_encode_rows(png, info, pixels, width, height, stride, grey16, compression);
  }
  png_destroy_write_struct(png ? &png : nullptr, info ? &info : nullptr);
  const bool closed = std::fclose(state.file) == 0;
  if (!ok) return Status::error(StatusCode::kIoError, "writing '%s': %s", path.c_str(), state.error[0] ? state.error : "PNG encoder failed");
  if (!closed) return Status::error(StatusCode::kIoError, "writing '%s' failed", path.c_str());
  return Status::ok();
}

// --- JPEG -------------------------------------------------------------------------------------

// One TurboJPEG handle per call: it owns libjpeg's state, freed on every path.
class JpegHandle {
 public:
  JpegHandle() : h_(tjInitDecompress()) {}
  ~JpegHandle() {
    if (h_) tjDestroy(h_);
  }
  JpegHandle(const JpegHandle&) = delete;
  JpegHandle& operator=(const JpegHandle&) = delete;
  tjhandle get() const { return h_; }

 private:
  tjhandle h_;
};

Status jpeg_header(const JpegHandle& h, std::span<const uint8_t> bytes, const char* what, int* w, int* ht,
                   int* colourspace) {
  if (!h.get()) return Status::error(StatusCode::kOutOfMemory, "%s: JPEG decoder could not start", what);
  int subsampling = 0;
  if (tjDecompressHeader3(h.get(), bytes.data(), static_cast<unsigned long>(bytes.size()), w, ht, &subsampling,
                          colourspace) != 0) {
    return Status::error(StatusCode::kCorruptData, "%s: JPEG: %s", what, tjGetErrorStr2(h.get()));
  }
  return Status::ok();
}

}  // namespace

ImageFormat sniff_image_format(std::span<const uint8_t> bytes) {
  if (bytes.size() >= 8 && std::memcmp(bytes.data(), kPngSignature, 8) == 0) return ImageFormat::kPng;
  if (bytes.size() >= 3 && bytes[0] == 0xFF && bytes[1] == 0xD8 && bytes[2] == 0xFF) return ImageFormat::kJpeg;
  return ImageFormat::kUnknown;
}

Expected<ImageInfo> read_image_info(std::span<const uint8_t> bytes, const char* what) {
  ImageInfo info;
  info.format = sniff_image_format(bytes);
  if (info.format == ImageFormat::kPng) {
    // The first chunk is IHDR: length 13, width, height, bit depth, colour type.
    if (bytes.size() < 8 + 8 + 13 || std::memcmp(bytes.data() + 12, "IHDR", 4) != 0)
      return Status::error(StatusCode::kCorruptData, "%s: PNG without its IHDR header", what);
    const uint8_t* ihdr = bytes.data() + 16;
    info.width = big_endian32(ihdr);
    info.height = big_endian32(ihdr + 4);
    info.depth_bits = ihdr[8] == 16 ? 16 : 8;
    switch (ihdr[9]) {
      case 0: info.channels = 1; break;
      case 2: info.channels = 3; break;
      case 3: info.channels = 3; break;
      case 4: info.channels = 2; break;
      case 6: info.channels = 4; break;
      default: return Status::error(StatusCode::kCorruptData, "%s: PNG colour type %u", what, unsigned(ihdr[9]));
    }
    if (!info.width || !info.height || info.width > 0x7FFFFFFF || info.height > 0x7FFFFFFF)
      return Status::error(StatusCode::kCorruptData, "%s: PNG size %ux%u", what, info.width, info.height);
    return info;
  }
  if (info.format == ImageFormat::kJpeg) {
    JpegHandle h;
    int w = 0, ht = 0, cs = 0;
    EP_RETURN_IF_ERROR(jpeg_header(h, bytes, what, &w, &ht, &cs));
    info.width = uint32_t(w);
    info.height = uint32_t(ht);
    info.channels = cs == TJCS_GRAY ? 1 : cs == TJCS_CMYK || cs == TJCS_YCCK ? 4 : 3;
    info.depth_bits = 8;
    return info;
  }
  return Status::error(StatusCode::kCorruptData, "%s: neither a JPEG nor a PNG file", what);
}

Status decode_bgr8(std::span<const uint8_t> bytes, uint8_t* dst, uint32_t width, uint32_t height, const char* what) {
  const ImageFormat f = sniff_image_format(bytes);
  if (f == ImageFormat::kPng) return png_decode(bytes, PngTarget::kBgr8, dst, width, height, what);
  if (f != ImageFormat::kJpeg) {
    return Status::error(StatusCode::kCorruptData, "%s: %s", what,
                         bytes.empty() ? "empty file" : "neither a JPEG nor a PNG file");
  }
  JpegHandle h;
  int w = 0, ht = 0, cs = 0;
  EP_RETURN_IF_ERROR(jpeg_header(h, bytes, what, &w, &ht, &cs));
  if (uint32_t(w) != width || uint32_t(ht) != height)
    return Status::error(StatusCode::kCorruptData, "%s: the image is %dx%d, %ux%u expected", what, w, ht, width, height);
  // Warnings (a truncated scan above all) stop the decode: half an image is not an image.
  const int flags = TJFLAG_STOPONWARNING | TJFLAG_LIMITSCANS;
  if (tjDecompress2(h.get(), bytes.data(), static_cast<unsigned long>(bytes.size()), dst, w, w * 3, ht, TJPF_BGR,
                    flags) != 0) {
    return Status::error(StatusCode::kCorruptData, "%s: JPEG: %s", what, tjGetErrorStr2(h.get()));
  }
  return Status::ok();
}

Status decode_grey16(std::span<const uint8_t> bytes, uint16_t* dst, uint32_t width, uint32_t height,
                     const char* what) {
  if (sniff_image_format(bytes) != ImageFormat::kPng) {
    return Status::error(StatusCode::kCorruptData, "%s: %s", what,
                         bytes.empty() ? "empty file" : "a 16-bit image must be a PNG file");
  }
  return png_decode(bytes, PngTarget::kGrey16, reinterpret_cast<uint8_t*>(dst), width, height, what);
}

Status write_png_bgr8(const std::string& path, const uint8_t* bgr, uint32_t width, uint32_t height, size_t stride,
                      int compression) {
  return png_encode(path, bgr, width, height, stride, false, compression);
}

Status write_png_grey16(const std::string& path, const uint16_t* grey, uint32_t width, uint32_t height,
                        int compression) {
  return png_encode(path, reinterpret_cast<const uint8_t*>(grey), width, height, size_t(width) * 2, true, compression);
}

}  // namespace ep::io
