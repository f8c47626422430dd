// Elementwise op family: out = act(a), act(a + b), act(a * b), act(a * scale[c] + shift[c]).
// Tensors are float arrays whose length is a multiple of 4 (vec4 access).
#pragma once

#include <cstdint>

#include "embodied/core/status.h"
#include "embodied/ops/activation.h"
#include "embodied/vk/graph.h"

namespace ep::ops {

enum class ElementwiseOp : uint32_t { kCopy = 0, kAdd = 1, kMul = 2, kScaleShift = 3 };

struct ElementwiseParams {
  ElementwiseOp op = ElementwiseOp::kAdd;
  Activation act = Activation::kNone;
  uint32_t count = 0;     // floats, a multiple of 4
  uint32_t channels = 0;  // kScaleShift: floats per row (multiple of 4); b = [scale[channels], shift[channels]]
};

// `b` may be an invalid View for kCopy.
Status record_elementwise(vk::GraphBuilder& g, const ElementwiseParams& p, vk::View a, vk::View b, vk::View out);

void elementwise_reference(const ElementwiseParams& p, const float* a, const float* b, float* out);

}  // namespace ep::ops
