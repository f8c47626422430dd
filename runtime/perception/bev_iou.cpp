#include "embodied/perception/bev_iou.h"

#include <algorithm>
#include <cmath>

namespace ep::perception {
namespace {

constexpr double kRelativeTolerance = 1e-9;
constexpr double kMinUnion = 1e-8;
// A convex quadrilateral clipped by 4 half-planes keeps at most 8 vertices; each clip adds at
// most one, because a vertex within the tolerance never makes a crossing.
constexpr int kMaxVertices = 8;

struct Polygon {
  double x[kMaxVertices];
  double y[kMaxVertices];
  int n = 0;
};

// One Sutherland-Hodgman step against the half-plane h - x >= 0 (kUpper) or h + x >= 0 of
// the coordinate x (kUseX) or y; side >= -tol is inside. Vertex k is emitted before the
// crossing on edge k -> k+1, as the reference orders them.
template <bool kUseX, bool kUpper>
void clip(const Polygon& in, double h, double tol, Polygon& out) {
  auto side = [&](int k) {
    const double c = kUseX ? in.x[k] : in.y[k];
    return kUpper ? h - c : h + c;
  };
  out.n = 0;
  if (in.n == 0) return;
  const double first = side(0);
  double s = first;
  for (int k = 0; k < in.n; ++k) {
    const int next = k + 1 == in.n ? 0 : k + 1;
    const double s_next = next == 0 ? first : side(next);
    if (s >= -tol && out.n < kMaxVertices) {
      out.x[out.n] = in.x[k];
      out.y[out.n] = in.y[k];
      ++out.n;
    }
    const bool crosses = (s > tol && s_next < -tol) || (s < -tol && s_next > tol);
    if (crosses && out.n < kMaxVertices) {
      const double t = s / (s - s_next);
      out.x[out.n] = in.x[k] + t * (in.x[next] - in.x[k]);
      out.y[out.n] = in.y[k] + t * (in.y[next] - in.y[k]);
      ++out.n;
    }
    s = s_next;
  }
}

// Shoelace area; the 8 slots (zero past n) are summed in numpy's pairwise order for 8 values.
double polygon_area(const Polygon& p) {
  double c[kMaxVertices] = {};
  for (int k = 0; k < p.n; ++k) {
    const int next = k + 1 == p.n ? 0 : k + 1;
    c[k] = p.x[k] * p.y[next] - p.y[k] * p.x[next];
  }
  const double sum = ((c[0] + c[1]) + (c[2] + c[3])) + ((c[4] + c[5]) + (c[6] + c[7]));
  return 0.5 * std::fabs(sum);
}

}  // namespace

BevBox make_bev_box(const BevRect& r) {
  BevBox b;
  b.x = r.x;
  b.y = r.y;
  b.dx = r.dx;
  b.dy = r.dy;
  b.cos = std::cos(r.angle);
  b.sin = std::sin(r.angle);
  const double hx = r.dx / 2, hy = r.dy / 2;
  const double local_x[4] = {-hx, hx, hx, -hx};
  const double local_y[4] = {-hy, -hy, hy, hy};
  for (int k = 0; k < 4; ++k) {
    b.corner_x[k] = (local_x[k] * b.cos - local_y[k] * b.sin) + r.x;
    b.corner_y[k] = (local_x[k] * b.sin + local_y[k] * b.cos) + r.y;
  }
  b.min_x = std::min({b.corner_x[0], b.corner_x[1], b.corner_x[2], b.corner_x[3]});
  b.max_x = std::max({b.corner_x[0], b.corner_x[1], b.corner_x[2], b.corner_x[3]});
  b.min_y = std::min({b.corner_y[0], b.corner_y[1], b.corner_y[2], b.corner_y[3]});
  b.max_y = std::max({b.corner_y[0], b.corner_y[1], b.corner_y[2], b.corner_y[3]});
  b.area = r.dx * r.dy;
  b.max_size = std::max(r.dx, r.dy);
  b.finite = std::isfinite(r.x) && std::isfinite(r.y) && std::isfinite(r.dx) &&
             std::isfinite(r.dy) && std::isfinite(r.angle) && std::isfinite(b.area);
  return b;
}

namespace {

double clip_tolerance(const BevBox& a, const BevBox& b) {
  return kRelativeTolerance * (1.0 + std::max(a.max_size, b.max_size));
}

// A's corners in b's frame (centre origin, axes along b).
void corners_in_frame_of(const BevBox& a, const BevBox& b, Polygon& p) {
  p.n = 4;
  for (int k = 0; k < 4; ++k) {
    const double wx = a.corner_x[k] - b.x, wy = a.corner_y[k] - b.y;
    p.x[k] = wx * b.cos + wy * b.sin;
    p.y[k] = -wx * b.sin + wy * b.cos;
  }
}

// Clips p by b's half-planes x <= hx, x >= -hx, y <= hy, y >= -hy, in that order; the area of
// what remains.
double clipped_area(Polygon& p, const BevBox& b, double tol) {
  const double hx = b.dx / 2, hy = b.dy / 2;
  // All four corners inside (within tol): no clip would change anything.
  bool inside = true;
  for (int k = 0; k < 4; ++k) {
    inside = inside && hx - p.x[k] >= -tol && hx + p.x[k] >= -tol && hy - p.y[k] >= -tol &&
             hy + p.y[k] >= -tol;
  }
  if (inside) return polygon_area(p);
  Polygon q;
  clip<true, true>(p, hx, tol, q);
  clip<true, false>(q, hx, tol, p);
  clip<false, true>(p, hy, tol, q);
  clip<false, false>(q, hy, tol, p);
  return polygon_area(p);
}

double iou_from(double inter, const BevBox& a, const BevBox& b) {
  const double union_area = a.area + b.area - inter;
  return inter / std::max(union_area, kMinUnion);
}

}  // namespace

double bev_intersection_area(const BevBox& a, const BevBox& b) {
  Polygon p;
  corners_in_frame_of(a, b, p);
  return clipped_area(p, b, clip_tolerance(a, b));
}

double bev_iou(const BevBox& a, const BevBox& b) {
  if (!a.finite || !b.finite) return std::nan("");
  return iou_from(bev_intersection_area(a, b), a, b);
}

BevThresholdTest bev_iou_above(const BevBox& a, const BevBox& b, double iou_thr) {
  if (!a.finite || !b.finite) return {};
  Polygon p;
  corners_in_frame_of(a, b, p);
  const double tol = clip_tolerance(a, b);
  // Every vertex the clipping keeps lies in the hull of a's corners and within tol of b, so the
  // intersection fits in the box spanned by both ranges (with slack for rounding); its area
  // bounds the computed one.
  const double hx = b.dx / 2, hy = b.dy / 2;
  const double slack = 4 * tol;
  const double ex = std::min(std::max({p.x[0], p.x[1], p.x[2], p.x[3]}), hx) -
                    std::max(std::min({p.x[0], p.x[1], p.x[2], p.x[3]}), -hx) + slack;
  const double ey = std::min(std::max({p.y[0], p.y[1], p.y[2], p.y[3]}), hy) -
                    std::max(std::min({p.y[0], p.y[1], p.y[2], p.y[3]}), -hy) + slack;
  if (!(ex > 0 && ey > 0)) return {};  // apart: the clipped polygon is empty
  const double inter_bound = std::min(a.area * (1 + 1e-9), ex * ey);
  if (iou_from(inter_bound, a, b) * (1 + 1e-9) <= iou_thr) return {};
  return {iou_from(clipped_area(p, b, tol), a, b) > iou_thr, true};
}

}  // namespace ep::perception
