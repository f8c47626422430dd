"""A numpy statement of the detection post-processing semantics, the oracle of
check_postprocess.py. Written from the specification (decode: spec 5.4; NMS: spec 5.5 with the
reference's exact-clipping IoU), independently of the C++ code; the reference's own tests cover
the reference on their side.

decode: float32 throughout, as torch computes it.
nms: float64 IoU by clipping A's corners (in B's frame) with B's half-planes, a vertex within
tol = 1e-9 (1 + largest size) of a line counting as on it; A is the lower candidate index.
Greedy per class, written directly: the best remaining box is kept and removes every remaining
box with IoU > thr.
"""
import numpy as np

F32 = np.float32


def _unit(v):
    norm = np.sqrt((v * v).sum(axis=1, keepdims=True))
    return v / (norm + F32(1e-8))


def _elementary(axis, angle):
    c, s = np.cos(angle), np.sin(angle)
    o, z = np.ones_like(angle), np.zeros_like(angle)
    rows = {"x": ((o, z, z), (z, c, -s), (z, s, c)),
            "y": ((c, z, s), (z, o, z), (-s, z, c)),
            "z": ((c, -s, z), (s, c, z), (z, z, o))}[axis]
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def decode(anchors, pred):
    """anchors [N,3], pred [N,12] (d0..d5, x_raw, y_raw), float32 -> [N,9] float32."""
    anchors = anchors.astype(F32)
    pred = pred.astype(F32)
    d = pred[:, :6]
    y = _unit(pred[:, 9:12])
    z = _unit(np.cross(pred[:, 6:9], y))
    x = np.cross(y, z)
    alpha = np.arctan2(-y[:, 0], y[:, 1])
    beta = np.arcsin(y[:, 2])
    gamma = np.arctan2(-x[:, 2], z[:, 2])
    re = np.matmul(np.matmul(_elementary("z", alpha), _elementary("x", beta)), _elementary("y", gamma))
    shift = np.stack([(d[:, 1] - d[:, 0]) / F32(2), (d[:, 3] - d[:, 2]) / F32(2),
                      (d[:, 5] - d[:, 4]) / F32(2)], axis=1)
    centre = np.stack([anchors[:, i] + (shift[:, 0] * re[:, i, 0] + shift[:, 1] * re[:, i, 1]
                                        + shift[:, 2] * re[:, i, 2]) for i in range(3)], axis=1)
    size = np.stack([d[:, 0] + d[:, 1], d[:, 2] + d[:, 3], d[:, 4] + d[:, 5]], axis=1)
    return np.concatenate([centre, size, np.stack([alpha, beta, gamma], axis=1)], axis=1).astype(F32)


def _corners(r):
    """[n,5] (x, y, dx, dy, angle) float64 -> x [n,4], y [n,4], counter-clockwise."""
    hx, hy = r[:, 2:3] / 2, r[:, 3:4] / 2
    lx = np.concatenate([-hx, hx, hx, -hx], axis=1)
    ly = np.concatenate([-hy, -hy, hy, hy], axis=1)
    c, s = np.cos(r[:, 4:5]), np.sin(r[:, 4:5])
    return (lx * c - ly * s) + r[:, 0:1], (lx * s + ly * c) + r[:, 1:2]


def _append(ox, oy, count, mask, x, y):
    rows = np.flatnonzero(mask & (count < 8))
    ox[rows, count[rows]] = x[rows]
    oy[rows, count[rows]] = y[rows]
    count[rows] += 1


def _clip(px, py, count, side, tol):
    n = len(px)
    rows = np.arange(n)
    ox, oy = np.zeros((n, 8)), np.zeros((n, 8))
    out = np.zeros(n, dtype=np.int64)
    for k in range(8):
        valid = k < count
        nxt = np.where(k + 1 >= count, 0, k + 1)
        s, s_next = side[:, k], side[rows, nxt]
        _append(ox, oy, out, valid & (s >= -tol), px[:, k], py[:, k])
        crosses = valid & (((s > tol) & (s_next < -tol)) | ((s < -tol) & (s_next > tol)))
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(crosses, s / (s - s_next), 0.0)
        _append(ox, oy, out, crosses, px[:, k] + t * (px[rows, nxt] - px[:, k]),
                py[:, k] + t * (py[rows, nxt] - py[:, k]))
    return ox, oy, out


def bev_iou(a, b):
    """Row-wise IoU of [n,5] rectangles a and b (float64); a is the clipped one."""
    n = len(a)
    ax, ay = _corners(a)
    c, s = np.cos(b[:, 4:5]), np.sin(b[:, 4:5])
    wx, wy = ax - b[:, 0:1], ay - b[:, 1:2]
    px, py = np.zeros((n, 8)), np.zeros((n, 8))
    px[:, :4] = wx * c + wy * s
    py[:, :4] = -wx * s + wy * c
    count = np.full(n, 4)
    tol = (1e-9 * (1.0 + np.maximum(np.maximum(a[:, 2], a[:, 3]), np.maximum(b[:, 2], b[:, 3]))))
    hx, hy = b[:, 2:3] / 2, b[:, 3:4] / 2
    for use_x, sign in ((True, -1), (True, 1), (False, -1), (False, 1)):
        coord, h = (px, hx) if use_x else (py, hy)
        side = h - coord if sign < 0 else h + coord
        px, py, count = _clip(px, py, count, side, tol)
    rows = np.arange(n)
    terms = np.zeros((n, 8))
    for k in range(8):
        nxt = np.where(k + 1 >= count, 0, k + 1)
        terms[:, k] = np.where(k < count, px[:, k] * py[rows, nxt] - py[:, k] * px[rows, nxt], 0.0)
    inter = 0.5 * np.abs(terms.sum(axis=1))
    union = a[:, 2] * a[:, 3] + b[:, 2] * b[:, 3] - inter
    iou = inter / np.maximum(union, 1e-8)
    finite = np.isfinite(a).all(axis=1) & np.isfinite(b).all(axis=1) & np.isfinite(a[:, 2] * a[:, 3]) \
        & np.isfinite(b[:, 2] * b[:, 3])
    return np.where(finite, iou, np.nan)


def nms(boxes, scores, score_thr=0.01, iou_thr=0.5):
    """boxes [M,>=7] float32, scores [M,C] float32 -> (candidate, label, score) of the kept."""
    bev = boxes[:, [0, 1, 3, 4, 6]].astype(np.float64)
    idx, lab, sc = [], [], []
    for c in range(scores.shape[1]):
        col = scores[:, c]
        ids = np.flatnonzero(col > F32(score_thr))
        alive = ids[np.argsort(-col[ids].astype(np.float64), kind="stable")]
        while len(alive):
            i, rest = alive[0], alive[1:]
            idx.append(i)
            lab.append(c)
            sc.append(col[i])
            if len(rest) == 0:
                break
            lo, hi = np.minimum(i, rest), np.maximum(i, rest)
            with np.errstate(invalid="ignore"):
                alive = rest[~(bev_iou(bev[lo], bev[hi]) > iou_thr)]
    return np.array(idx, dtype=np.int64), np.array(lab, dtype=np.int64), np.array(sc, dtype=F32)


def limit(idx, lab, sc, max_boxes):
    """The max_boxes best scores (ties: the earlier in output order), still in output order."""
    if len(idx) <= max_boxes:
        return idx, lab, sc
    keep = np.sort(np.argsort(-sc.astype(np.float64), kind="stable")[:max_boxes])
    return idx[keep], lab[keep], sc[keep]
