// MinkowskiInstanceNorm on sparse rows: per-channel mean and biased variance over all rows of
// the sample (counted on the device), y = (x - mean) / sqrt(var + eps) * weight + bias, with
// an optional fused activation (ReLU in MinkResNet's stem). Deterministic reductions.
#pragma once

#include <cstdint>
#include <span>

#include "embodied/core/status.h"
#include "embodied/ops/activation.h"
#include "embodied/vk/graph.h"

namespace ep::ops {

struct InstanceNormParams {
  uint32_t channels = 0;
  uint32_t capacity = 0;     // rows
  uint32_t count_index = 0;  // counts[] slot with the rows
  float eps = 1e-8f;         // MinkowskiInstanceNorm's default
  Activation act = Activation::kNone;
};

uint64_t instance_norm_scratch_bytes(const InstanceNormParams& p);  // partials + stats
// affine: [weight (C4*4 floats, zero padded), bias (C4*4)]
Status pack_instance_norm_affine(const InstanceNormParams& p, const float* weight, const float* bias, std::span<float> out);
uint64_t instance_norm_affine_floats(const InstanceNormParams& p);

Status record_instance_norm(vk::GraphBuilder& g, const InstanceNormParams& p, vk::View input, vk::View affine,
                            vk::View scratch, vk::View output, vk::View counts);

// Reference on unpadded [rows][C].
void instance_norm_reference(const InstanceNormParams& p, uint32_t rows, const float* in, const float* weight,
                             const float* bias, float* out);

}  // namespace ep::ops
