#include "embodied/eval/box_iou.h"

#include <algorithm>
#include <cmath>

namespace ep::eval {
namespace {

// A convex polytope as its faces, each a polygon wound counter-clockwise seen from outside.
// Fixed capacities: a box clipped by 6 planes has at most 12 faces of at most 10 vertices.
constexpr int kMaxFaces = 16;
constexpr int kMaxVertices = 16;

struct Polygon {
  Vec3 v[kMaxVertices];
  int n = 0;
};
struct Polytope {
  Polygon face[kMaxFaces];
  int n = 0;
};
struct Plane {  // inside: dot(normal, p) <= offset
  Vec3 normal;
  double offset;
};

Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

Polytope box_polytope(const Box9& box) {
  const std::array<Vec3, 8> c = box_corners(box);
  // Corner index = 4x + 2y + z after undoing the official order's swaps.
  static constexpr int kIndexOfBits[8] = {0, 1, 3, 2, 4, 5, 7, 6};
  auto at = [&](int x, int y, int z) { return c[kIndexOfBits[4 * x + 2 * y + z]]; };
  Polytope p;
  for (int axis = 0; axis < 3; ++axis) {
    for (int side = 0; side < 2; ++side) {
      Polygon& f = p.face[p.n++];
      // The square's corners in cyclic order over the two other axes.
      static constexpr int kCycle[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
      for (int k = 0; k < 4; ++k) {
        int bits[3];
        bits[axis] = side;
        bits[(axis + 1) % 3] = kCycle[k][0];
        bits[(axis + 2) % 3] = kCycle[k][1];
        f.v[f.n++] = at(bits[0], bits[1], bits[2]);
      }
      // (a+1, a+2) is a right-handed pair, so this winding faces +axis; flip the low side.
      if (side == 0) std::reverse(f.v, f.v + f.n);
    }
  }
  return p;
}

// The 6 half-spaces whose intersection is the box.
void box_planes(const Box9& box, Plane out[6]) {
  const Mat3 r = rotation_zxy(box.euler_zxy);
  for (int axis = 0; axis < 3; ++axis) {
    const Vec3 n = {r[0][axis], r[1][axis], r[2][axis]};
    const double c = dot(n, box.center);
    out[2 * axis] = {n, c + 0.5 * box.size[axis]};
    out[2 * axis + 1] = {{-n[0], -n[1], -n[2]}, -c + 0.5 * box.size[axis]};
  }
}

enum class ClipResult { kUnchanged, kCut, kEmpty, kOverflow };

// Replaces p by p ∩ {dot(n, x) <= d}. Distances within tol of the plane count as on it.
ClipResult clip(Polytope* p, const Plane& plane, double tol) {
  bool any_inside = false, any_outside = false;
  for (int f = 0; f < p->n; ++f) {
    for (int i = 0; i < p->face[f].n; ++i) {
      const double s = dot(plane.normal, p->face[f].v[i]) - plane.offset;
      any_inside |= s < -tol;
      any_outside |= s > tol;
    }
  }
  if (!any_inside) return ClipResult::kEmpty;  // at most a touching face or edge is left
  if (!any_outside) return ClipResult::kUnchanged;

  Polytope out;
  Vec3 cap[2 * kMaxFaces * 2];
  int cap_n = 0;
  for (int f = 0; f < p->n; ++f) {
    const Polygon& in = p->face[f];
    Polygon clipped;
    bool all_on = true;
    for (int i = 0; i < in.n; ++i) {
      const Vec3& cur = in.v[i];
      const Vec3& nxt = in.v[(i + 1) % in.n];
      const double sc = dot(plane.normal, cur) - plane.offset;
      const double sn = dot(plane.normal, nxt) - plane.offset;
      all_on &= std::fabs(sc) <= tol;
      if (sc <= tol) {
        if (clipped.n == kMaxVertices) return ClipResult::kOverflow;
        clipped.v[clipped.n++] = cur;
        if (sc >= -tol) {
          if (cap_n == static_cast<int>(std::size(cap))) return ClipResult::kOverflow;
          cap[cap_n++] = cur;
        }
      }
      if ((sc < -tol && sn > tol) || (sc > tol && sn < -tol)) {
        // From the inside end, so that both faces sharing the edge get the same point.
        const Vec3& a = sc < 0 ? cur : nxt;
        const Vec3& b = sc < 0 ? nxt : cur;
        const double sa = sc < 0 ? sc : sn, sb = sc < 0 ? sn : sc;
        const double t = sa / (sa - sb);
        const Vec3 x = {a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2])};
        if (clipped.n == kMaxVertices || cap_n == static_cast<int>(std::size(cap))) return ClipResult::kOverflow;
        clipped.v[clipped.n++] = x;
        cap[cap_n++] = x;
      }
    }
    // A face lying in the plane is replaced by the cap, which covers it.
    if (clipped.n >= 3 && !all_on) {
      if (out.n == kMaxFaces) return ClipResult::kOverflow;
      out.face[out.n++] = clipped;
    }
  }

  // The cap: the distinct points on the plane, ordered by angle about their centroid,
  // counter-clockwise seen from outside (along +normal).
  Polygon lid;
  for (int i = 0; i < cap_n; ++i) {
    bool seen = false;
    for (int j = 0; j < lid.n && !seen; ++j) {
      const Vec3 d = sub(cap[i], lid.v[j]);
      seen = std::fabs(d[0]) <= tol && std::fabs(d[1]) <= tol && std::fabs(d[2]) <= tol;
    }
    if (!seen) {
      if (lid.n == kMaxVertices) return ClipResult::kOverflow;
      lid.v[lid.n++] = cap[i];
    }
  }
  if (lid.n >= 3) {
    Vec3 centre = {0, 0, 0};
    for (int i = 0; i < lid.n; ++i)
      for (int k = 0; k < 3; ++k) centre[k] += lid.v[i][k] / lid.n;
    const Vec3& n = plane.normal;
    const Vec3 helper = std::fabs(n[0]) < 0.9 ? Vec3{1, 0, 0} : Vec3{0, 1, 0};
    const Vec3 u = cross(helper, n);
    const Vec3 w = cross(n, u);  // (u, w, n) right-handed
    double angle[kMaxVertices];
    for (int i = 0; i < lid.n; ++i) {
      const Vec3 d = sub(lid.v[i], centre);
      angle[i] = std::atan2(dot(d, w), dot(d, u));
    }
    for (int i = 1; i < lid.n; ++i) {  // insertion sort by angle
      for (int j = i; j > 0 && angle[j] < angle[j - 1]; --j) {
        std::swap(angle[j], angle[j - 1]);
        std::swap(lid.v[j], lid.v[j - 1]);
      }
    }
    if (out.n == kMaxFaces) return ClipResult::kOverflow;
    out.face[out.n++] = lid;
  }
  *p = out;
  return ClipResult::kCut;
}

// Divergence theorem: the sum of signed tetrahedra from `origin` over the fan of every face.
double volume(const Polytope& p, const Vec3& origin) {
  double six_v = 0;
  for (int f = 0; f < p.n; ++f) {
    const Polygon& g = p.face[f];
    const Vec3 a = sub(g.v[0], origin);
    for (int i = 1; i + 1 < g.n; ++i) six_v += dot(a, cross(sub(g.v[i], origin), sub(g.v[i + 1], origin)));
  }
  return six_v / 6.0;
}

}  // namespace

Expected<double> intersection_volume(const Box9& a, const Box9& b) {
  EP_RETURN_IF_ERROR(check_box(a, "IoU box A"));
  EP_RETURN_IF_ERROR(check_box(b, "IoU box B"));
  const double va = box_volume(a), vb = box_volume(b);
  if (va <= 0 || vb <= 0) return 0.0;

  // Tolerance for "on the plane": a few hundred ulps of the scene's coordinate scale.
  double scale = 0;
  for (const Box9* box : {&a, &b})
    for (int k = 0; k < 3; ++k) scale = std::max({scale, std::fabs(box->center[k]), box->size[k]});
  const double tol = 1e-12 * scale;

  Polytope p = box_polytope(a);
  Plane planes[6];
  box_planes(b, planes);
  for (const Plane& plane : planes) {
    switch (clip(&p, plane, tol)) {
      case ClipResult::kEmpty: return 0.0;
      case ClipResult::kOverflow: return Status(StatusCode::kInternal, "box IoU: polytope capacity exceeded");
      case ClipResult::kUnchanged: case ClipResult::kCut: break;
    }
  }
  const double v = volume(p, a.center);
  return std::clamp(v, 0.0, std::min(va, vb));
}

Expected<double> box_iou(const Box9& a, const Box9& b) {
  EP_ASSIGN_OR_RETURN(const double inter, intersection_volume(a, b));
  const double uni = box_volume(a) + box_volume(b) - inter;
  return uni > 0 ? inter / uni : 0.0;
}

}  // namespace ep::eval
