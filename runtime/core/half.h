// IEEE 754 binary16 ("half") conversion on the host, for weights stored as halves (the shaders
// widen them with unpackHalf2x16 and compute in fp32).
#pragma once

#include <cstddef>
#include <cstdint>

namespace ep {

// Round to nearest, ties to even; too large becomes +-inf, NaN stays a (quiet) NaN, values below
// the smallest subnormal round to +-0.
uint16_t float_to_half(float f);
float half_to_float(uint16_t h);

void floats_to_halves(const float* in, size_t count, uint16_t* out);

}  // namespace ep
