// The ops' name for the host's half conversion (core/half.h): weights stored as halves.
#pragma once

#include "embodied/core/half.h"

namespace ep::ops {

using ep::float_to_half;
using ep::floats_to_halves;
using ep::half_to_float;

}  // namespace ep::ops
