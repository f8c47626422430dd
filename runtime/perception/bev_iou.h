// Exact bird's-eye-view IoU of two rotated rectangles, the overlap test of the detection NMS.
//
// A rectangle is (x, y) centre, (dx, dy) full sizes and a counter-clockwise angle about z. The
// area of A ∩ B is found as the reference does it: A's corners, expressed in B's frame, are
// clipped by B's four half-planes (Sutherland-Hodgman) and the shoelace formula sums what
// remains. Everything is float64, as in the reference (which keeps no point-in-box margin; a
// vertex within tol = 1e-9 * (1 + largest size) of a clipping line counts as on it).
// IoU = inter / max(area_a + area_b - inter, 1e-8). The result depends on which box is A: the
// NMS always passes the lower candidate index as A, like the reference.
#pragma once

namespace ep::perception {

struct BevRect {
  double x = 0, y = 0, dx = 0, dy = 0, angle = 0;
};

// What the pairwise tests need, computed once per box.
struct BevBox {
  double x = 0, y = 0, dx = 0, dy = 0;
  double cos = 1, sin = 0;
  double corner_x[4] = {}, corner_y[4] = {};  // counter-clockwise from local (-dx/2, -dy/2)
  double min_x = 0, max_x = 0, min_y = 0, max_y = 0;  // axis-aligned bounds of the corners
  double area = 0;
  double max_size = 0;  // max(dx, dy), for the clipping tolerance
  bool finite = true;   // every value above is finite; a non-finite box never overlaps
};

BevBox make_bev_box(const BevRect& r);

// Area of a ∩ b by clipping a's corners with b's half-planes.
double bev_intersection_area(const BevBox& a, const BevBox& b);

// inter / max(area_a + area_b - inter, 1e-8); NaN for a non-finite box.
double bev_iou(const BevBox& a, const BevBox& b);

// Whether bev_iou(a, b) > iou_thr (>= 0), with the same answer, but a cheap bound first: the
// area of the box spanned by a's corners (in b's frame) cut to b. `exact` says whether the
// clipping had to run.
struct BevThresholdTest {
  bool above = false;
  bool exact = false;
};
BevThresholdTest bev_iou_above(const BevBox& a, const BevBox& b, double iou_thr);

}  // namespace ep::perception
