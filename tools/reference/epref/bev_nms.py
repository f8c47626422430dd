"""Per-class rotated bird's-eye-view NMS (the official _single_scene_multiclass_nms + nms3d).

IoU of two rotated rectangles (centre x, y, sizes dx, dy, CCW angle) is exact (polygon
clipping), float64 and vectorised over box pairs. NMS computes the IoU of every
potentially overlapping pair once (bounding circles), then runs the greedy pass per class.
"""
import numpy as np

_EPS = 1e-9


def rect_corners(b: np.ndarray) -> np.ndarray:
    """[n, 5] (x, y, dx, dy, angle) -> [n, 4, 2] corners, counter-clockwise."""
    hx, hy = b[:, 2] / 2, b[:, 3] / 2
    local = np.stack([np.stack([-hx, -hy], 1), np.stack([hx, -hy], 1),
                      np.stack([hx, hy], 1), np.stack([-hx, hy], 1)], axis=1)
    c, s = np.cos(b[:, 4])[:, None], np.sin(b[:, 4])[:, None]
    x = local[..., 0] * c - local[..., 1] * s + b[:, 0:1]
    y = local[..., 0] * s + local[..., 1] * c + b[:, 1:2]
    return np.stack([x, y], axis=-1)


def _to_local(points: np.ndarray, b: np.ndarray) -> np.ndarray:
    """World points [n, k, 2] in the frame of rectangles b [n, 5] (centre origin, axes along b)."""
    c, s = np.cos(b[:, 4])[:, None], np.sin(b[:, 4])[:, None]
    dx = points[..., 0] - b[:, 0:1]
    dy = points[..., 1] - b[:, 1:2]
    return np.stack([dx * c + dy * s, -dx * s + dy * c], axis=-1)


def _next_vertex(values: np.ndarray, count: np.ndarray) -> np.ndarray:
    """values[:, i + 1], wrapping to values[:, 0] at i = count - 1 (rows are compacted)."""
    idx = np.arange(values.shape[1])[None, :]
    wrap = (idx + 1 >= count[:, None])
    if values.ndim == 3:
        wrap = wrap[..., None]
    return np.where(wrap, values[:, :1], np.roll(values, -1, axis=1))


def _clip_half_plane(poly: np.ndarray, count: np.ndarray, side: np.ndarray, tol: np.ndarray):
    """Sutherland-Hodgman step. poly [n, 8, 2] (first `count` rows valid), side [n, 8] >= 0
    inside. A vertex within tol of the line counts as inside and never makes a crossing, so a
    convex k-gon gives at most k + 1 vertices. Returns the compacted result and its counts."""
    n, m = side.shape
    valid = np.arange(m)[None, :] < count[:, None]
    side_next = _next_vertex(side, count)
    poly_next = _next_vertex(poly, count)
    inside = side >= -tol
    crosses = valid & (((side > tol) & (side_next < -tol)) | ((side < -tol) & (side_next > tol)))
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(crosses, side / (side - side_next), 0.0)
    crossing = poly + t[..., None] * (poly_next - poly)
    slots = np.stack([poly, crossing], axis=2).reshape(n, 2 * m, 2)
    keep = np.stack([valid & inside, crosses], axis=2).reshape(n, 2 * m)
    pos = np.cumsum(keep, axis=1) - 1
    rows = np.broadcast_to(np.arange(n)[:, None], keep.shape)
    ok = keep & (pos < m)
    out = np.zeros((n, m, 2))
    out[rows[ok], pos[ok]] = slots[ok]
    return out, np.minimum(keep.sum(axis=1), m)


def intersection_area(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise intersection area of rotated rectangles a[i] and b[i], [n, 5] each.

    A's corners in B's frame, clipped by B's four half-planes (Sutherland-Hodgman), then the
    shoelace area. Coincident or touching edges give degenerate vertices, not errors.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if len(a) == 0:
        return np.zeros(0)
    poly = np.zeros((len(a), 8, 2))
    poly[:, :4] = _to_local(rect_corners(a), b)
    count = np.full(len(a), 4)
    hx, hy = b[:, 2:3] / 2, b[:, 3:4] / 2
    tol = _EPS * (1.0 + np.maximum(np.maximum(a[:, 2:3], a[:, 3:4]), np.maximum(b[:, 2:3], b[:, 3:4])))
    for axis, sign, h in ((0, 1, hx), (0, -1, hx), (1, 1, hy), (1, -1, hy)):
        poly, count = _clip_half_plane(poly, count, h - sign * poly[..., axis], tol)
    q = _next_vertex(poly, count)
    idx = np.arange(poly.shape[1])[None, :]
    cross = np.where(idx < count[:, None], poly[..., 0] * q[..., 1] - poly[..., 1] * q[..., 0], 0)
    return 0.5 * np.abs(cross.sum(axis=1))


def bev_iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise rotated BEV IoU, inter / max(area_a + area_b - inter, 1e-8)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    inter = intersection_area(a, b)
    union = a[:, 2] * a[:, 3] + b[:, 2] * b[:, 3] - inter
    return inter / np.maximum(union, 1e-8)


def iou_upper_bound(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """A cheap bound IoU <= x / (A + B - x), x = min(A, B, axis-aligned-bounding-box overlap)."""
    def half_extent(r):
        c, s = np.abs(np.cos(r[:, 4])), np.abs(np.sin(r[:, 4]))
        return (r[:, 2] * c + r[:, 3] * s) / 2, (r[:, 2] * s + r[:, 3] * c) / 2
    ax, ay = half_extent(a)
    bx, by = half_extent(b)
    ox = np.minimum(a[:, 0] + ax, b[:, 0] + bx) - np.maximum(a[:, 0] - ax, b[:, 0] - bx)
    oy = np.minimum(a[:, 1] + ay, b[:, 1] + by) - np.maximum(a[:, 1] - ay, b[:, 1] - by)
    area_a, area_b = a[:, 2] * a[:, 3], b[:, 2] * b[:, 3]
    x = np.minimum(np.minimum(area_a, area_b), np.maximum(ox, 0) * np.maximum(oy, 0))
    return x / np.maximum(area_a + area_b - x, 1e-8)



def suppressing_pairs(bev: np.ndarray, share, iou_thr: float, chunk: int = 512):
    """Pairs i < j of rows of bev [M, 5] with BEV IoU > iou_thr, among those share(i, j) allows.

    Bounding circles, then iou_upper_bound with a relative margin (no pair is lost to
    rounding), then the exact IoU of what is left.
    """
    r = 0.5 * np.hypot(bev[:, 2], bev[:, 3])
    xy = bev[:, :2]
    out_i, out_j = [np.zeros(0, dtype=np.int64)], [np.zeros(0, dtype=np.int64)]
    for start in range(0, len(bev), chunk):
        stop = min(start + chunk, len(bev))
        d2 = ((xy[start:stop, None, :] - xy[None, start:, :]) ** 2).sum(-1)
        near = d2 <= (r[start:stop, None] + r[None, start:]) ** 2
        ii, jj = np.nonzero(near)
        ii, jj = ii + start, jj + start
        upper = jj > ii
        ii, jj = ii[upper], jj[upper]
        ok = share(ii, jj)
        ii, jj = ii[ok], jj[ok]
        ok = iou_upper_bound(bev[ii], bev[jj]) * (1 + 1e-9) > iou_thr
        ii, jj = ii[ok], jj[ok]
        ok = bev_iou(bev[ii], bev[jj]) > iou_thr
        out_i.append(ii[ok])
        out_j.append(jj[ok])
    return np.concatenate(out_i), np.concatenate(out_j)


def greedy_keep(order: np.ndarray, pair_i: np.ndarray, pair_j: np.ndarray, n: int) -> np.ndarray:
    """Greedy NMS over box ids `order` (best first), given their over-threshold pairs."""
    rank = np.full(n, -1, dtype=np.int64)
    rank[order] = np.arange(len(order))
    ri, rj = rank[pair_i], rank[pair_j]
    early, late = np.minimum(ri, rj), np.maximum(ri, rj)
    suppressed = np.zeros(len(order), dtype=bool)
    if len(early):
        s = np.argsort(early, kind="stable")
        early, late = early[s], late[s]
        starts = np.flatnonzero(np.r_[True, early[1:] != early[:-1]])
        ends = np.r_[starts[1:], len(early)]
        for a, b in zip(starts.tolist(), ends.tolist()):
            if not suppressed[early[a]]:
                suppressed[late[a:b]] = True
    return order[~suppressed]


def multiclass_nms(boxes: np.ndarray, scores: np.ndarray, score_thr: float = 0.01,
                   iou_thr: float = 0.5):
    """boxes [M, >=7] (x, y, z, dx, dy, dz, yaw, ...), scores [M, C].

    For c = 0..C-1: candidates with score > score_thr, sorted by score descending (stable:
    ties keep the lower candidate first); greedily, each kept box suppresses the later boxes
    with BEV IoU > iou_thr. Returns (candidate index, label, score) of the kept boxes, by class
    then rank. The IoU of a pair is computed once for all classes it shares.
    """
    boxes = np.asarray(boxes, dtype=np.float64)
    scores = np.asarray(scores)
    member = scores > np.asarray(score_thr, dtype=scores.dtype)   # float32 compare, as torch
    active = np.flatnonzero(member.any(axis=1))
    bev = boxes[active][:, [0, 1, 3, 4, 6]]
    classes = np.packbits(member[active], axis=1)                  # the classes of each box

    def share(i, j):
        return (classes[i] & classes[j]).any(axis=1)

    pi, pj = suppressing_pairs(bev, share, iou_thr)
    pi, pj = active[pi], active[pj]
    keep_idx, keep_label, keep_score = [], [], []
    for c in np.flatnonzero(member.any(axis=0)):
        ids = np.flatnonzero(member[:, c])
        order = ids[np.argsort(-scores[ids, c].astype(np.float64), kind="stable")]
        both = member[pi, c] & member[pj, c]
        kept = greedy_keep(order, pi[both], pj[both], len(boxes))
        keep_idx.append(kept)
        keep_label.append(np.full(len(kept), c, dtype=np.int64))
        keep_score.append(scores[kept, c])
    if not keep_idx:
        return (np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64),
                np.zeros(0, dtype=scores.dtype))
    return np.concatenate(keep_idx), np.concatenate(keep_label), np.concatenate(keep_score)
