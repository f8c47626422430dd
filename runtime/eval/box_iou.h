// Exact 3D IoU of two oriented 9-DoF boxes, as the official benchmark measures it (pytorch3d's
// box3d_overlap on the corners): box A is clipped by the 6 half-spaces of box B, one plane at a
// time, and the volume of the convex polytope that remains is summed over its faces. Expect
// agreement with pytorch3d to ~1e-6, not bit-equality. Boxes that touch, share faces or have
// a zero extent are handled: their overlap is 0 (or the shared volume), never NaN.
#pragma once

#include "embodied/core/status.h"
#include "embodied/eval/box9.h"

namespace ep::eval {

// Volume of A ∩ B; kInvalidArgument for a box with a non-finite value or a negative size.
Expected<double> intersection_volume(const Box9& a, const Box9& b);

// |A ∩ B| / |A ∪ B|, 0 when the union is empty.
Expected<double> box_iou(const Box9& a, const Box9& b);

}  // namespace ep::eval
