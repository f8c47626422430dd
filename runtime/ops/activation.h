// Activations fused into op shaders; values match shaders/include/activation.glsl.
#pragma once

#include <cmath>
#include <cstdint>

namespace ep::ops {

enum class Activation : uint32_t { kNone = 0, kRelu = 1, kElu = 2, kGelu = 3, kSigmoid = 4 };

inline float activate(float x, Activation a) {
  switch (a) {
    case Activation::kRelu: return x > 0.f ? x : 0.f;
    case Activation::kElu: return x > 0.f ? x : std::expm1(x);
    case Activation::kGelu: return 0.5f * x * (1.f + std::erf(x * 0.70710678118654752f));
    case Activation::kSigmoid: return 1.f / (1.f + std::exp(-x));
    case Activation::kNone: break;
  }
  return x;
}

}  // namespace ep::ops
