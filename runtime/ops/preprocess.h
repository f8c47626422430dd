// Image preprocessing on the device, as the official data preprocessor does it after the resize:
// 8-bit BGR interleaved pixels -> C4 floats [V][1][H][W][4] = ((R, G, B) - mean) / std and a zero
// 4th channel. V views lie back to back in both tensors, so the op works on one pixel stream.
// The input tensor holds V*H*W*3 bytes, rounded up to whole 32-bit words (bgr_bytes()).
#pragma once

#include <cstdint>

#include "embodied/core/status.h"
#include "embodied/vk/graph.h"

namespace ep::ops {

struct PreprocessParams {
  uint32_t views = 1;
  uint32_t height = 0, width = 0;
  float mean[3] = {123.675f, 116.28f, 103.53f};  // R, G, B, on the 0..255 scale
  float std[3] = {58.395f, 57.12f, 57.375f};
  uint64_t pixels() const { return uint64_t(views) * height * width; }
  uint64_t bgr_bytes() const { return (pixels() * 3 + 3) / 4 * 4; }  // input binding size
  uint64_t out_floats() const { return pixels() * 4; }
};

Status validate(const PreprocessParams& p);

Status record_preprocess(vk::GraphBuilder& g, const PreprocessParams& p, vk::View bgr, vk::View out);

// `bgr` holds pixels() * 3 bytes.
void preprocess_reference(const PreprocessParams& p, const uint8_t* bgr, float* out);

}  // namespace ep::ops
